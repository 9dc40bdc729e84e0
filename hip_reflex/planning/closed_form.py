"""
The primitive's explicit formulas: segment durations, switching fractions, STB and Pratt.

Upright at ``T`` fixes the segment durations ``t1, t2, t3`` and the
switching fractions ``(a, b)`` (paper Eq. 20, :func:`switch_fractions`).
The STB (``a = 1/4, b = 3/4``, Eq. 17) reduces to a monotone quartic in one
variable (:func:`stb_duration`) and Pratt's single bang (Eqs. 9, 11) has its
duration in closed form (:func:`pratt_duration`).
"""

import math

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter, InvalidState
from hip_reflex.planning.solver_bounds import _capture_error, _check_params

__all__ = ['pratt_duration', 'stb_duration', 'switch_fractions']

#: Iteration cap of the solvers' Newton iterations.
_MAX_ITER = 100


def _durations(T, u0, v0, sigma):
    """Segment durations ``(t1, t2, t3)`` [s] of the upright-at-T primitive (Eq. 20)."""
    t2 = 0.5 * T + 0.5 * v0 / sigma
    if t2 <= 0.0:
        return 0.0, 0.0, T
    if t2 >= T:
        return 0.0, T, 0.0
    p_term = 0.5 * T * T + (u0 + v0 * T) / sigma
    t1 = T - 0.5 * t2 - 0.5 * p_term / t2
    if t1 < 0.0:
        t1 = 0.0
    elif t1 > T - t2:
        t1 = T - t2
    return t1, t2, T - t1 - t2


def _fractions(T, u0, v0, sigma):
    """Switching fractions ``(a, b)`` in [0, 1] from the durations (0.25, 0.75 at T = 0)."""
    if T <= 0.0:
        return 0.25, 0.75
    t1, t2, _ = _durations(T, u0, v0, sigma)
    a = min(1.0, max(0.0, t1 / T))
    return a, min(1.0, max(a, (t1 + t2) / T))


def switch_fractions(T, sign, theta0, theta_dot0, params):
    """
    Switching fractions ``(a, b)`` that make the posture upright at ``T`` (Eq. 20).

    ``M = 1/2 + v0 / (2 sigma T)``, ``N = 1/2 + (u0 + v0 T) / (sigma T^2)``,
    ``a = 1 - N/(2M) - M/2``, ``b = 1 - N/(2M) + M/2`` with
    ``(u0, v0) = sign * (theta0, theta_dot0)``.  The values are returned even
    when they are infeasible (outside ``0 <= a <= b <= 1``).

    Parameters
    ----------
    T : float
        Duration [s], > 0.
    sign : int
        +1 or -1.
    theta0, theta_dot0 : float
        Initial pitch [rad] and rate [rad/s].
    params : LipfmParams
        Model parameters.

    Returns
    -------
    tuple of float
        ``(a, b)``.

    """
    params = _check_params(params)
    T = _checks.real('T', T, InvalidParameter, positive=True)
    if sign not in (1, -1):
        raise InvalidParameter(f'sign must be +1 or -1, got {sign!r}')
    u0 = sign * _checks.real('theta0', theta0, InvalidState)
    v0 = sign * _checks.real('theta_dot0', theta_dot0, InvalidState)
    sigma = params.sigma
    m_term = 0.5 + v0 / (2.0 * sigma * T)
    n_term = 0.5 + (u0 + v0 * T) / (sigma * T * T)
    if m_term == 0.0:
        raise InvalidParameter(f'M = 0 at T={T!r}: (a, b) undetermined (a single bang)')
    base = 1.0 - n_term / (2.0 * m_term)
    return base - 0.5 * m_term, base + 0.5 * m_term


def stb_duration(s0, params):
    """
    Duration ``T_STB`` [s] of the STB primitive for offset ``s0`` [m/s] (Eq. 17).

    With ``a = 1/4, b = 3/4`` and ``z = e^{-omega T / 4}``, ``S(T) = 0`` reads
    ``(1 - z)^3 (1 + z) = |S0| / Phi``; with ``w = 1 - z`` this is
    ``2 w^3 - w^4 = |S0| / Phi``, convex and increasing on [0, 1], solved by
    Newton's method from the right (monotone, quadratic convergence).

    Raises
    ------
    UnrecoverableDisturbance
        ``reason='capture_limit'`` if ``|s0| >= Phi``.

    """
    params = _check_params(params)
    s0 = _checks.real('s0', s0, InvalidState)
    return _stb_duration(s0, params)


def _stb_duration(s0, params):
    phi = params.phi
    c = abs(s0) / phi
    if c >= 1.0:
        raise _capture_error(s0, params)
    if c == 0.0:
        return 0.0
    w = c ** (1.0 / 3.0)
    for _ in range(_MAX_ITER):
        r = w * w * w * (2.0 - w) - c
        dr = 2.0 * w * w * (3.0 - 2.0 * w)
        step = r / dr
        w -= step
        if abs(step) <= 1e-16 * w:
            break
    if w >= 1.0:
        # |S0| within rounding of Phi: the root u = 1 - w lies at T = infinity;
        # the caller turns that into a duration_limit refusal.
        return math.inf
    return -4.0 * math.log1p(-w) / params.omega


def pratt_duration(s0, params):
    """
    Duration [s] of Pratt's single bang (paper Eqs. 9, 11): ``ln(Phi/(Phi-|S0|))/omega``.

    Raises
    ------
    UnrecoverableDisturbance
        ``reason='capture_limit'`` if ``|s0| >= Phi``.

    """
    params = _check_params(params)
    s0 = _checks.real('s0', s0, InvalidState)
    if abs(s0) >= params.phi:
        raise _capture_error(s0, params)
    return -math.log1p(-abs(s0) / params.phi) / params.omega
