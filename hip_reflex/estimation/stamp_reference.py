"""
The receiver's ``now`` for the estimator's future-stamp check (ROS-free).

:meth:`hip_reflex.estimation.estimator.Estimator.update_joints` (and ``update_imu``)
reject a sample stamped later than ``now + future_tolerance``.  Which
``now``?  The receiver's clock alone is not enough:

* a robot whose clock is *behind* the receiver's (a simulator stamping from
  0 s while the receiver runs on the system clock, an unsynchronised
  computer) would pass any bad stamp, and one far-future sample accepted
  makes every later good sample ``stale_stamp``: the node stops commanding;
* a robot whose clock is *ahead* would have every good sample rejected;
* with ``use_sim_time`` the ROS clock reads 0 until the first ``/clock``.

So the reference is the stream's own time base, advanced by the receiver's
clock: after an accepted sample stamped ``s_k`` that arrived when the
receiver's clock read ``c_k``, a sample arriving at ``c`` is checked against

    now = s_k + max(c - c_k, 0)

i.e. a stream may not run ahead of the receiver's clock by more than the
tolerance since its last accepted sample.  A constant offset between the two
clocks (any size) and a simulator slower or faster than real time pass; a
stamp that jumps far ahead of the stream is rejected (``future_stamp``).
The offset is re-learned from every accepted sample, so a slow drift passes.

The tolerance is the estimator's ``future_tolerance``; the nodes use
:data:`STREAM_TOLERANCE` (1 h): a legitimate stream does not run ahead of
the receiver's clock at all (a paused robot pauses the stamps and lets the
clock run), corrupted stamps are mostly far off (a flipped high bit of
``sec`` is 2^16 s and more), and a test that fakes gaps of 1000 s in the
stamps must still be served.

Where no reference exists the check is off (``now`` is None): before the
first accepted sample, while the receiver's clock is not valid (``None``:
ROS time under ``use_sim_time`` before ``/clock``) and right after such a
sample.  Two re-syncs bound any lock-out to ``resync_after`` samples:

* the sender's time base really jumped forward (a clock step, the first NTP
  sync of a robot that booted at 0 s): after ``resync_after`` consecutive
  ``future_stamp`` rejections the next sample is taken without the check;
* a bad stamp within the tolerance was accepted, or the sender's time went
  back (a restarted simulation, a robot reboot): after ``resync_after``
  consecutive ``stale_stamp`` rejections :meth:`StampReference.rejected`
  returns True and the caller resets the estimator (it forgets the last
  samples; the next samples are taken as new).
"""

from typing import Optional

#: Future tolerance [s] the nodes give the estimator (see the module docstring).
STREAM_TOLERANCE = 3600.0


class StampReference:
    """
    Reference time of one sensor stream for the future-stamp check.

    Parameters
    ----------
    resync_after : int
        Consecutive ``future_stamp`` rejections after which the next sample
        is accepted without the check (the sender's time base moved), >= 1.

    Raises
    ------
    ValueError
        If ``resync_after`` is not an int >= 1.

    """

    def __init__(self, resync_after: int = 5):
        if isinstance(resync_after, bool) or not isinstance(resync_after, int) \
                or resync_after < 1:
            raise ValueError(f'resync_after must be an int >= 1, got {resync_after!r}')
        self.resync_after = resync_after
        self._stamp = None  # [s] stamp of the last accepted sample
        self._clock = None  # [s] receiver's clock when it arrived
        self._future_run = 0  # consecutive future_stamp rejections
        self._stale_run = 0  # consecutive stale_stamp rejections
        self.resyncs = 0

    def now(self, clock: Optional[float]) -> Optional[float]:
        """
        Return ``now`` [s] for a sample arriving at receiver time ``clock`` [s].

        None (no check) without a reference, with an invalid clock (None), or
        when a re-sync is due.
        """
        if clock is None or self._stamp is None or self._future_run >= self.resync_after:
            return None
        elapsed = clock - self._clock  # [s]
        return self._stamp + (elapsed if elapsed > 0.0 else 0.0)

    def accepted(self, stamp: float, clock: Optional[float]) -> None:
        """Record an accepted sample stamped ``stamp`` [s] that arrived at ``clock`` [s]."""
        if self._future_run >= self.resync_after:
            self.resyncs += 1
        self._future_run = self._stale_run = 0
        if clock is None:
            self._stamp = self._clock = None  # no valid clock: no reference
        else:
            self._stamp, self._clock = stamp, clock

    def rejected(self, reason: Optional[str]) -> bool:
        """
        Record a rejected sample (``reason`` as the estimator counts it).

        Returns
        -------
        bool
            True when this was the ``resync_after``-th ``stale_stamp`` in a row:
            the caller resets the estimator (and this reference is reset, counted
            in ``resyncs``).

        """
        if reason == 'future_stamp':
            self._future_run += 1
        elif reason == 'stale_stamp':
            self._stale_run += 1
            if self._stale_run >= self.resync_after:
                self.reset()
                self.resyncs += 1
                return True
        return False

    def reset(self) -> None:
        """Forget the reference (with the estimator's reset)."""
        self._stamp = self._clock = None
        self._future_run = self._stale_run = 0
