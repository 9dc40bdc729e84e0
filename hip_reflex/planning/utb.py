"""
The UTB solve: the sign Table 1 assigns, then the unique root of ``S(T) = 0``.

With the posture sign ``p`` and ``T_min`` (:mod:`hip_reflex.model.posture`)
the sign is ``p`` iff ``p S0 >= -Phi G``; the root of ``h(T) = c - g(T)``
on ``[T_min, max_duration]`` is found by a bracketed, safeguarded Newton
iteration.  The input is validated by the caller
(:func:`hip_reflex.planning.solver.solve_primitive`).
"""

import math

from hip_reflex.model.posture import offset_gap, posture_lambda, posture_sign, posture_t_min
from hip_reflex.planning.closed_form import _fractions, _MAX_ITER, _stb_duration
from hip_reflex.planning.solver_bounds import _capture_error, _duration_error

#: Newton stops when ``|h| = |S(T)| e^{-omega T} / Phi`` is at rounding level
#: (``S(T)`` then within ``1e-16 Phi e^{omega T}``), or the step is below
#: ``_T_RTOL * T`` (``S`` then within about ``omega Phi _T_RTOL T``).
_H_TOL = 1e-16
_T_RTOL = 1e-14


def _residual(T, c, u0, v0, w, sigma):
    """``h(T) = c - g(T)`` and ``dh/dT`` for one sign (``c = sgn S0 / Phi``)."""
    t2 = 0.5 * T + 0.5 * v0 / sigma
    p_term = 0.5 * T * T + (u0 + v0 * T) / sigma
    if t2 > 1e-300:
        k = p_term / (t2 * t2)
        t1 = T - 0.5 * t2 - 0.5 * p_term / t2
    else:
        k = 2.0
        t1 = 0.0
    if t1 < 0.0:
        t1 = 0.0
    t12 = t1 + t2
    if t12 > T:
        t12 = T
    e1 = math.exp(-w * t1)
    e12 = math.exp(-w * t12)
    e_t = math.exp(-w * T)
    g = 1.0 - 2.0 * e1 + 2.0 * e12 - e_t
    dg = w * (0.5 * (k - 1.0) * e1 - 0.5 * (1.0 + k) * e12 + e_t)
    return c - g, -dg


def _solve_utb(s0, theta0, theta_dot0, params, t_max):
    """Return ``(sign, T, a, b)`` of the unique UTB solution (no validation)."""
    w = params.omega
    sigma = params.sigma
    phi = params.phi
    if abs(s0) >= phi:
        raise _capture_error(s0, params)
    p = posture_sign(theta0, theta_dot0, sigma)
    if p == 0:
        # Upright resting trunk: the STB (a = 1/4, b = 3/4) is the UTB solution.
        sign = 1 if s0 >= 0.0 else -1
        T = _stb_duration(s0, params)
        if T > t_max:
            raise _duration_error(T, t_max, s0, params, 'S0 is close to Phi')
        return sign, T, 0.25, 0.75
    t_min = posture_t_min(theta0, theta_dot0, sigma, p)
    if t_min > t_max:
        raise _duration_error(t_min, t_max, s0, params,
                              'the trunk posture alone needs T_min longer than that')
    lam = posture_lambda(theta0, theta_dot0, sigma, p, t_min)
    gap = offset_gap(w, t_min, lam)
    sign = p if p * s0 >= -phi * gap else -p
    c = sign * s0 / phi
    u0 = sign * theta0
    v0 = sign * theta_dot0
    # h(T_min) = c - g(T_min) with g(T_min) = -G for sign p and +G for -p.
    h_lo = c + gap if sign == p else c - gap
    if h_lo == 0.0:
        T = t_min
    else:
        h_hi, _ = _residual(t_max, c, u0, v0, w, sigma)
        if h_hi > 0.0:
            raise _duration_error(math.inf, t_max, s0, params, 'no root of S(T) = 0 in time')
        T = _newton(c, u0, v0, w, sigma, t_min, t_max, params)
    return (sign, T) + _fractions(T, u0, v0, sigma)


def _newton(c, u0, v0, w, sigma, lo, hi, params):
    """Safeguarded Newton for ``h(T) = 0`` on ``[lo, hi]`` with ``h(lo) > 0 > h(hi)``."""
    # Initial guess: the STB duration for the same normalised offset if it lies
    # inside the bracket, else 1/8 of the way into it (6 evaluations on average).
    T = lo + 0.125 * (hi - lo)
    if 0.0 < c < 1.0:
        guess = _stb_duration(c * params.phi, params)
        if lo < guess < hi:
            T = guess
    for _ in range(_MAX_ITER):
        h, dh = _residual(T, c, u0, v0, w, sigma)
        if abs(h) <= _H_TOL:
            return T
        if h > 0.0:
            lo = T
        else:
            hi = T
        if dh < 0.0:
            t_new = T - h / dh
            if not lo < t_new < hi:
                t_new = 0.5 * (lo + hi)
        else:
            t_new = 0.5 * (lo + hi)
        if abs(t_new - T) <= _T_RTOL * T or hi - lo <= _T_RTOL * hi:
            return t_new
        T = t_new
    return T
