"""
Constraints along a primitive beyond the paper (pitch, friction), computed analytically.

- Trunk pitch: on each constant-torque piece ``theta(t)`` is a quadratic, so
  its peak ``|theta|`` is at a piece end or at the vertex ``theta_dot = 0``.
- Friction: with the vertical force ``F_z = m g`` (LIPM), Eq. (2) gives
  ``F_x = (m g x - tau) / z0 = m x_ddot``, i.e. ``|F_x| / (m g) =
  |x - x_eq| / z0`` with ``x_eq = tau / (m g)``.  On a piece ``x - x_eq =
  (A e^{omega t} + B e^{-omega t}) / (2 omega)`` is extremal at a piece end or
  where ``A e^{2 omega t} = B``.  After ``T`` the torque is zero and, on the
  stable orbit, ``|x|`` only decays, so ``[0, T]`` covers all time.

"""

import math

from hip_reflex.model.lipfm import _advance, as_state

__all__ = ['friction_peak', 'pitch_peak']


def _pieces(state, params, primitive):
    """Yield ``(start_state, duration, tau)`` for each non-empty torque piece."""
    s = as_state(state).as_tuple()
    for duration, tau in primitive.segments():
        if duration > 0.0:
            yield s, duration, tau
            s = _advance(s, params, tau, duration)


def pitch_peak(state, params, primitive):
    """
    Peak ``|theta(t)|`` [rad] for ``t`` in ``[0, T]`` under the primitive.

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        State at the start of the primitive.
    params : LipfmParams
        Model parameters.
    primitive : Primitive
        The torque profile.

    Returns
    -------
    float
        ``max |theta(t)|`` over ``[0, T]`` (``|theta0|`` if ``T = 0``).

    """
    start = as_state(state).as_tuple()
    peak = abs(start[2])
    for s, duration, tau in _pieces(start, params, primitive):
        theta, theta_dot = s[2], s[3]
        alpha = tau / params.inertia
        end = theta + duration * (theta_dot + 0.5 * alpha * duration)
        peak = max(peak, abs(end))
        if alpha != 0.0:
            t_vertex = -theta_dot / alpha
            if 0.0 < t_vertex < duration:
                peak = max(peak, abs(theta - 0.5 * theta_dot * theta_dot / alpha))
    return peak


def friction_peak(state, params, primitive):
    """
    Peak ``|F_x| / (m g)`` [-] for ``t`` in ``[0, T]`` (Eq. 2 with ``F_z = m g``).

    Compare with the friction coefficient ``mu``.  Without torque (``T = 0``)
    this is ``|x0| / z0``.

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        State at the start of the primitive.
    params : LipfmParams
        Model parameters.
    primitive : Primitive
        The torque profile.

    Returns
    -------
    float
        ``max |F_x| / (m g)``.

    """
    start = as_state(state).as_tuple()
    w = params.omega
    z0 = params.com_height
    peak = abs(start[0]) / z0
    for s, duration, tau in _pieces(start, params, primitive):
        x_eq = tau / (params.mass * params.gravity)
        amp_s = w * (s[0] - x_eq) + s[1]  # A: coefficient of e^{+omega t}
        amp_d = w * (s[0] - x_eq) - s[1]  # B: coefficient of e^{-omega t}
        growth = math.exp(w * duration)
        peak = max(peak, abs(s[0] - x_eq) / z0,
                   abs(amp_s * growth + amp_d / growth) / (2.0 * w * z0))
        if amp_s != 0.0 and amp_d / amp_s > 0.0:
            t_ext = 0.5 * math.log(amp_d / amp_s) / w
            if 0.0 < t_ext < duration:
                e = math.exp(w * t_ext)
                peak = max(peak, abs(amp_s * e + amp_d / e) / (2.0 * w * z0))
    return peak
