"""
The Commander's cold start: the first push waits for the torque gains to be identified.

Right after start the online identifier has not seen the robot's response
yet, so a closed-loop follower would plan on an unchecked model.
:class:`ColdStart` defers such a push (the LQR alone meanwhile) until the
identifier has fitted ``cold_samples`` more windows or ``cold_wait`` has
passed, then re-states it at the current time and state.
"""

from dataclasses import replace
from typing import Optional

from hip_reflex.estimation.adaptation import TorqueGainIdentifier
from hip_reflex.estimation.detector import DisturbanceEvent


class ColdStart:
    """
    Hold back one push while the torque gains are identified.

    Parameters
    ----------
    identifier : TorqueGainIdentifier or None
        The online identifier (None: adaptation off, nothing is deferred).

    """

    def __init__(self, identifier: Optional[TorqueGainIdentifier]):
        self._identifier = identifier
        self._deferred = None  # (event, identifier samples then)

    @property
    def pending(self) -> bool:
        """Return whether a push is waiting."""
        return self._deferred is not None

    def clear(self) -> None:
        """Forget the waiting push."""
        self._deferred = None

    def defer(self, event: DisturbanceEvent) -> bool:
        """
        Return True if ``event`` is held back (the identification is still cold).

        A push is held back once: the one re-stated by :meth:`ready` is planned.
        """
        ident = self._identifier
        if (self._deferred is None and ident is not None
                and ident.samples < ident.config.cold_samples):
            self._deferred = (event, ident.samples)
            return True
        return False

    def ready(self, now: float, state, initial, omega: float,
              phi: float) -> Optional[DisturbanceEvent]:
        """
        Return the deferred push re-stated at ``now``, or None to keep waiting.

        Ready once the identifier has ``cold_samples`` windows more than at the
        push or ``cold_wait`` has passed; the plan starts from the current state
        ``initial`` (a LipfmState: ``state``'s, with the CoM the Commander
        corrects; ``S = omega x + x_dot``, recoverable if ``|S| < phi``: the model
        in use).
        """
        event, samples = self._deferred
        cfg = self._identifier.config
        if (self._identifier.samples < samples + cfg.cold_samples
                and now - event.stamp < cfg.cold_wait):
            return None
        s0 = omega * initial.x + initial.x_dot
        return replace(event, stamp=state.stamp, state=state, initial=initial, s0=s0,
                       recoverable=abs(s0) < phi, margin=1.0 - abs(s0) / phi)
