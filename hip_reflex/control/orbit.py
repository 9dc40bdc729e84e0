"""
The stable orbit of the LIPFM: the part of a state with ``S = 0``, and the deviation from it.

Unforced, that part decays like ``e^{-omega t}`` to the upright rest; the
followers' hand-over box and the LQR's orbit tail act on the deviation from
it.
"""

import math

__all__ = ['orbit_deviation', 'orbit_reference']


def orbit_reference(state, omega, elapsed=0.0):
    """
    Return the stable-orbit part of ``state`` after ``elapsed`` seconds of free decay.

    With ``S = omega x + x_dot`` and ``D = omega x - x_dot`` (paper Eq. 6),
    the part with ``S = 0`` is ``x_ref = D / (2 omega)``, ``x_dot_ref =
    -omega x_ref``; unforced, it decays like ``e^{-omega t}`` to the upright
    rest.  Returns ``(x_ref, x_dot_ref, 0, 0)`` at ``elapsed``.
    """
    x_ref = (omega * state[0] - state[1]) / (2.0 * omega) * math.exp(-omega * elapsed)
    return x_ref, -omega * x_ref, 0.0, 0.0


def orbit_deviation(state, omega):
    """Return ``state`` minus its stable-orbit part (:func:`orbit_reference`)."""
    ref = orbit_reference(state, omega)
    return state[0] - ref[0], state[1] - ref[1], state[2], state[3]
