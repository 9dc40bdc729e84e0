"""
The measured tick period of a control loop (ROS-free).

A controller on a real robot or a real-time simulator is not ticked exactly
at its configured rate: a sample is dropped, a tick runs late, the robot's
driver runs at another rate than configured.  :class:`TickPeriod` learns the
period from the stamps it is given, so that the control law holds each
command for the time it will really be held, and counts the periods that
were missed.

The period is the median of the last ``window`` intervals: a single gap (a
dropped sample, a reset of a simulator's time) does not move it, a sustained
change of rate is followed within ``window / 2`` ticks.  Written by hand: a
running median of a few numbers, nothing a library adds to.
"""

from collections import deque
import math
from typing import Optional


class TickPeriod:
    """
    Running median of the intervals between ticks, and a count of missed periods.

    Parameters
    ----------
    nominal : float
        The configured period [s], > 0: the estimate until three intervals
        are in.
    window : int
        Intervals kept, >= 3.

    Raises
    ------
    ValueError
        If ``nominal`` is not finite and > 0, or ``window`` < 3.

    """

    #: An interval longer than this many periods is a gap (periods were missed).
    GAP = 1.5

    def __init__(self, nominal: float, window: int = 15):
        if not (isinstance(nominal, (int, float)) and math.isfinite(nominal)
                and nominal > 0.0):
            raise ValueError(f'TickPeriod.nominal must be finite and > 0, got {nominal!r}')
        if isinstance(window, bool) or not isinstance(window, int) or window < 3:
            raise ValueError(f'TickPeriod.window must be an int >= 3, got {window!r}')
        self.nominal = float(nominal)
        self._intervals = deque(maxlen=window)
        self._period = self.nominal
        self._last: Optional[float] = None
        self.missed = 0  # periods skipped, in all

    @property
    def period(self) -> float:
        """Return the measured period [s] (the median of the recent intervals)."""
        return self._period

    def tick(self, stamp: float) -> int:
        """
        Record a tick at ``stamp`` [s]; return how many periods were missed before it.

        A repeated stamp is ignored; a stamp before the last one starts a new
        time base (a restarted simulator): the next interval is measured from
        it (0 missed either way).  An interval of
        ``n`` periods with ``n > GAP`` missed ``round(n) - 1`` (at least 1).
        """
        last, self._last = self._last, stamp
        if last is None or not stamp > last:
            return 0
        interval = stamp - last
        period = self._period
        missed = max(1, int(round(interval / period)) - 1) if interval > self.GAP * period else 0
        self.missed += missed
        intervals = self._intervals
        intervals.append(interval)
        if len(intervals) >= 3:
            ordered = sorted(intervals)
            half = len(ordered) // 2
            if len(ordered) % 2:
                self._period = ordered[half]
            else:
                self._period = 0.5 * (ordered[half - 1] + ordered[half])
        return missed
