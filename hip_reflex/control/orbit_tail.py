"""
The orbit tail: the LQR after a closed-loop hand-over, on the deviation from the stable orbit.

``tau = clip(-K (s - s_ref(t)))`` with ``s_ref`` the stable-orbit part of the
state at the hand-over decaying like ``e^{-omega t}``
(:func:`hip_reflex.control.replanner.orbit_reference`): the LQR then corrects
only what is off the orbit instead of pulling the CoM back itself (which costs
a trunk excursion that it restores only slowly).
"""

from typing import Optional

from hip_reflex.control.lqr import saturated_law
from hip_reflex.control.replanner import orbit_reference


class OrbitTail:
    """
    The reference of the LQR from a hand-over on.

    Parameters
    ----------
    stamp : float
        Time of the hand-over [s].
    state : tuple of 4 float
        ``(x, x_dot, theta, theta_dot)`` at the hand-over.

    """

    def __init__(self, stamp: float, state):
        self._stamp = stamp
        self._handed = state

    def torque(self, now: float, state, gain, omega: float, tau_max: float,
               bias: float = 0.0) -> Optional[float]:
        """
        Return the tail LQR torque [N m] at ``now``, or None once the orbit has decayed.

        ``state`` is the estimate (``x``, ``x_dot``, ``theta``, ``theta_dot``);
        after ``30 / omega`` the reference is nothing (the plain LQR from then on).
        ``bias`` [N m] is added before the clip (the torque that holds a
        payload, :mod:`hip_reflex.control.payload`; ``state`` and the
        hand-over state are then the corrected ones).
        """
        elapsed = now - self._stamp
        if elapsed * omega > 30.0:
            return None
        ref = orbit_reference(self._handed, omega, max(elapsed, 0.0))
        return saturated_law(gain, state.x - ref[0], state.x_dot - ref[1],
                             state.theta, state.theta_dot, tau_max, bias)
