"""
What the primitive solvers accept, how long a primitive may last, and how they refuse.

The input checks (a LIPFM state as four validated floats, a
:class:`~hip_reflex.model.lipfm.LipfmParams`), the longest primitive solved
for (:data:`DEFAULT_MAX_GROWTH`, :func:`default_max_duration`) and the
:class:`~hip_reflex.errors.UnrecoverableDisturbance` raised at the capture
limit ``|S0| >= Phi`` (``'capture_limit'``) and beyond that duration
(``'duration_limit'``).
"""

import math

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter, UnrecoverableDisturbance
from hip_reflex.model.lipfm import LipfmParams, LipfmState

__all__ = ['DEFAULT_MAX_GROWTH', 'default_max_duration']


#: Default bound on the growth ``e^{omega T}`` of the unstable mode during a
#: primitive.  The end-point error of ``S`` is about ``eps * Phi * e^{omega T}``
#: (rounding of ``S0`` alone is amplified that much), so 1e6 keeps it below
#: 1e-9 m/s.  ``max_duration`` overrides it.
DEFAULT_MAX_GROWTH = 1.0e6


def default_max_duration(params):
    """Return the default longest primitive ``ln(DEFAULT_MAX_GROWTH) / omega`` [s]."""
    return math.log(DEFAULT_MAX_GROWTH) / params.omega


def _state_tuple(state):
    """Return ``(x, x_dot, theta, theta_dot)`` as validated floats (fast path)."""
    if isinstance(state, LipfmState):
        return state.x, state.x_dot, state.theta, state.theta_dot
    return LipfmState.from_sequence(state).as_tuple()


def _check_params(params):
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    return params


def _max_duration(params, max_duration):
    if max_duration is None:
        return default_max_duration(params)
    return _checks.real('max_duration', max_duration, InvalidParameter, positive=True)


def _capture_error(s0, params):
    phi = params.phi
    return UnrecoverableDisturbance(
        f'|S0| = {abs(s0):.6g} m/s >= Phi = {phi:.6g} m/s (paper Eq. 13): '
        f'no hip torque within tau_max can restore balance, by {abs(s0) - phi:.3g} m/s',
        'capture_limit', abs(s0), phi, 1.0 - abs(s0) / phi)


def _duration_error(needed, t_max, s0, params, what):
    return UnrecoverableDisturbance(
        f'{what}: the primitive would need {needed:.6g} s > max_duration {t_max:.6g} s',
        'duration_limit', needed, t_max, 1.0 - abs(s0) / params.phi)
