"""
Solve the hip-torque primitive that restores balance and posture (paper section 4).

For a sign ``sgn`` and duration ``T``, the bang-bang-bang primitive
(:mod:`hip_reflex.planning.primitives`) leaves (DESIGN.md 4.2, paper Eqs. 17, 19, 34)::

    S(T) e^{-omega T} = S0 - sgn Phi g(T),
    g(T) = 1 - 2 e^{-omega a T} + 2 e^{-omega b T} - e^{-omega T}
    theta_dot(T) = theta_dot0 + sgn sigma T (1 + 2a - 2b)
    theta(T) = theta0 + theta_dot0 T + sgn sigma T^2 / 2 (1 + 4a - 4b - 2a^2 + 2b^2)

Upright at ``T`` fixes ``(a, b)`` (Eq. 20).  The solver works with the
segment durations ``t1 = a T``, ``t2 = (b - a) T``, ``t3 = (1 - b) T``, with
``u0 = sgn theta0``, ``v0 = sgn theta_dot0``::

    t2 = T/2 + v0 / (2 sigma)                   (theta_dot(T) = 0)
    P  = T^2/2 + (u0 + v0 T) / sigma
    t1 = T - t2/2 - P / (2 t2)                   (theta(T) = 0)

The feasible set ``0 <= a <= b <= 1`` is exactly ``[T_min, inf)`` for both
signs (:mod:`hip_reflex.model.posture`), both signs give the same bang-bang at
``T_min``, and ``g`` increases from ``-+G`` there to 1 (docs/paper_notes.md),
so exactly one sign has a root of ``S(T) = 0``, and it is unique: the sign is
``p`` iff ``p S0 >= -Phi G`` (Table 1), and the root is found by a bracketed,
safeguarded Newton iteration.  :func:`solve_universal` is the slow reference
that assumes none of this (it scans both signs over the feasible set of
Eq. 20 for the first sign change and refines with brentq).

"""

import math

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter, InvalidState, UnrecoverableDisturbance
from hip_reflex.model.lipfm import LipfmParams, LipfmState
from hip_reflex.model.posture import offset_gap, posture_lambda, posture_sign, posture_t_min
from hip_reflex.model.table1 import kind_for
from hip_reflex.planning.limits import friction_peak, pitch_peak
from hip_reflex.planning.primitives import Primitive
import numpy as np
from scipy.optimize import brentq

__all__ = ['DEFAULT_MAX_GROWTH', 'SOLVER_KINDS', 'default_max_duration', 'solve_primitive',
           'solve_universal', 'stb_duration', 'pratt_duration', 'switch_fractions']

#: Accepted ``kind`` values of :func:`solve_primitive`.
SOLVER_KINDS = ('STB', 'ATB', 'UTB', 'PRATT', 'auto')

#: Default bound on the growth ``e^{omega T}`` of the unstable mode during a
#: primitive.  The end-point error of ``S`` is about ``eps * Phi * e^{omega T}``
#: (rounding of ``S0`` alone is amplified that much), so 1e6 keeps it below
#: 1e-9 m/s.  ``max_duration`` overrides it.
DEFAULT_MAX_GROWTH = 1.0e6

#: Posture (rad, rad/s) and offset (m/s) magnitudes that STB / ATB treat as zero.
ZERO_TOL = 1.0e-12

_MAX_ITER = 100
#: Newton stops when ``|h| = |S(T)| e^{-omega T} / Phi`` is at rounding level
#: (``S(T)`` then within ``1e-16 Phi e^{omega T}``), or the step is below
#: ``_T_RTOL * T`` (``S`` then within about ``omega Phi _T_RTOL T``).
_H_TOL = 1e-16
_T_RTOL = 1e-14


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


def _capture_error(s0, params):
    phi = params.phi
    return UnrecoverableDisturbance(
        f'|S0| = {abs(s0):.6g} m/s >= Phi = {phi:.6g} m/s (paper Eq. 13): '
        f'no hip torque within tau_max can restore balance, by {abs(s0) - phi:.3g} m/s',
        'capture_limit', abs(s0), phi, 1.0 - abs(s0) / phi)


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


def _max_duration(params, max_duration):
    if max_duration is None:
        return default_max_duration(params)
    return _checks.real('max_duration', max_duration, InvalidParameter, positive=True)


def _duration_error(needed, t_max, s0, params, what):
    return UnrecoverableDisturbance(
        f'{what}: the primitive would need {needed:.6g} s > max_duration {t_max:.6g} s',
        'duration_limit', needed, t_max, 1.0 - abs(s0) / params.phi)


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


def _fractions(T, u0, v0, sigma):
    """Switching fractions ``(a, b)`` in [0, 1] from the durations (0.25, 0.75 at T = 0)."""
    if T <= 0.0:
        return 0.25, 0.75
    t1, t2, _ = _durations(T, u0, v0, sigma)
    a = min(1.0, max(0.0, t1 / T))
    return a, min(1.0, max(a, (t1 + t2) / T))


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


def _validate_kind(kind):
    if kind not in SOLVER_KINDS:
        raise InvalidParameter(f'kind must be one of {SOLVER_KINDS}, got {kind!r}')


def solve_primitive(state, params, kind='auto', *, theta_max=None, mu=None,
                    max_duration=None):
    """
    Hip-torque primitive that restores balance (and posture) from ``state``.

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        ``[x, x_dot, theta, theta_dot]`` right after the push (or now, when
        re-planning mid-primitive).
    params : LipfmParams
        Model parameters (scale ``tau_max`` down to keep torque headroom).
    kind : {'auto', 'UTB', 'STB', 'ATB', 'PRATT'}
        ``'UTB'``: the universal bang-bang-bang, valid for every state;
        ``'STB'``: requires an upright resting trunk (``|theta|, |theta_dot|
        <= 1e-12``); ``'ATB'``: requires ``|S0| <= 1e-12`` m/s; both give the
        same primitive as UTB for such states.  ``'PRATT'``: the single bang
        of Eq. (9), which restores S only.  ``'auto'``: the kind Table 1
        assigns (:func:`hip_reflex.model.table1.classify_disturbance`).
    theta_max : float, optional
        Trunk pitch limit [rad]: reject primitives whose peak ``|theta(t)|``
        (analytic, :func:`hip_reflex.planning.limits.pitch_peak`) exceeds it.
    mu : float, optional
        Friction coefficient: reject primitives with peak ``|F_x| > mu m g``
        (Eq. 2, :func:`hip_reflex.planning.limits.friction_peak`).
    max_duration : float, optional
        Longest acceptable primitive [s]; default
        ``ln(DEFAULT_MAX_GROWTH) / omega`` (the exactness bound, see
        :data:`DEFAULT_MAX_GROWTH`).

    Returns
    -------
    Primitive
        With the smallest feasible ``T`` over both signs (it is unique).  The
        exact LIPFM under it ends with ``S = theta = theta_dot = 0`` (PRATT:
        ``S = 0`` only) up to rounding (about ``1e-16 Phi e^{omega T}``).

    Raises
    ------
    UnrecoverableDisturbance
        With ``reason`` ``'capture_limit'`` (``|S0| >= Phi``),
        ``'duration_limit'``, ``'pitch_limit'`` or ``'friction_limit'``.
    InvalidState, InvalidParameter
        For malformed input (the message names the value).

    """
    x, x_dot, theta0, theta_dot0 = _state_tuple(state)
    params = _check_params(params)
    _validate_kind(kind)
    t_max = _max_duration(params, max_duration)
    s0 = params.omega * x + x_dot
    if kind == 'auto':
        kind = kind_for(s0, theta0, theta_dot0)
    if kind == 'PRATT':
        T = pratt_duration(s0, params)
        if T > t_max:
            raise _duration_error(T, t_max, s0, params, 'S0 is close to Phi')
        prim = Primitive._trusted('PRATT', 1 if s0 >= 0.0 else -1, T, 1.0, 1.0, params.tau_max)
    else:
        if kind == 'STB' and (abs(theta0) > ZERO_TOL or abs(theta_dot0) > ZERO_TOL):
            raise InvalidState(f'STB needs an upright resting trunk (|theta|, |theta_dot| <= '
                               f'{ZERO_TOL:g}), got theta={theta0!r}, theta_dot={theta_dot0!r}; '
                               "use kind='UTB'")
        if kind == 'ATB' and abs(s0) > ZERO_TOL:
            raise InvalidState(f'ATB needs S0 = 0 (|S0| <= {ZERO_TOL:g} m/s), got S0={s0!r}; '
                               "use kind='UTB'")
        sign, T, a, b = _solve_utb(s0, theta0, theta_dot0, params, t_max)
        prim = Primitive._trusted(kind, sign, T, a, b, params.tau_max)
    if theta_max is not None or mu is not None:
        _check_limits((x, x_dot, theta0, theta_dot0), params, prim, theta_max, mu, s0)
    return prim


def _check_limits(state, params, prim, theta_max, mu, s0):
    margin = 1.0 - abs(s0) / params.phi
    if theta_max is not None:
        theta_max = _checks.real('theta_max', theta_max, InvalidParameter, positive=True)
        peak = pitch_peak(state, params, prim)
        if peak > theta_max:
            raise UnrecoverableDisturbance(
                f'peak |theta| = {peak:.6g} rad along the {prim.kind} primitive exceeds '
                f'theta_max = {theta_max:.6g} rad by {peak - theta_max:.3g} rad',
                'pitch_limit', peak, theta_max, margin)
    if mu is not None:
        mu = _checks.real('mu', mu, InvalidParameter, positive=True)
        peak = friction_peak(state, params, prim)
        if peak > mu:
            raise UnrecoverableDisturbance(
                f'peak |F_x| / (m g) = {peak:.6g} along the {prim.kind} primitive exceeds '
                f'mu = {mu:.6g} by {peak - mu:.3g} (Eq. 2)',
                'friction_limit', peak, mu, margin)


def solve_universal(state, params, *, max_duration=None, n_scan=2000):
    """
    Solve by the reference universal method (DESIGN.md 4.2): slow, assumption-free.

    For ``sgn`` in {+1, -1}: scan ``T`` on a fine grid of ``(0, T_max]``,
    keep the grid points where Eq. (20) gives ``0 <= a <= b <= 1`` (adding the
    edges of that set, located by bisection on the same predicate), find the
    first sign change of ``S(T) e^{-omega T}`` on each feasible run of the grid
    (or an exact zero), refine it with :func:`scipy.optimize.brentq`, and
    return the smallest root over both signs.  It does not use the posture
    sign, ``T_min``, the Table 1 rule or monotonicity, so tests use it to
    check :func:`solve_primitive` and Table 1.

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        Initial state.
    params : LipfmParams
        Model parameters.
    max_duration : float, optional
        As in :func:`solve_primitive`.
    n_scan : int, optional
        Grid points per sign (geometric in ``T``).

    Returns
    -------
    Primitive
        ``kind='UTB'``.

    Raises
    ------
    UnrecoverableDisturbance
        ``'capture_limit'`` or ``'duration_limit'`` (no root found).

    """
    x, x_dot, theta0, theta_dot0 = _state_tuple(state)
    params = _check_params(params)
    t_max = _max_duration(params, max_duration)
    w, sigma, phi = params.omega, params.sigma, params.phi
    s0 = w * x + x_dot
    if abs(s0) >= phi:
        raise _capture_error(s0, params)
    if s0 == 0.0 and theta0 == 0.0 and theta_dot0 == 0.0:
        return Primitive('UTB', 1, 0.0, 0.25, 0.75, params.tau_max)
    grid = np.geomspace(t_max * 1e-6, t_max, n_scan)
    best = None
    for sign in (1, -1):
        u0, v0 = sign * theta0, sign * theta_dot0

        def fractions(T, u0=u0, v0=v0):
            m_term = 0.5 + v0 / (2.0 * sigma * T)
            n_term = 0.5 + (u0 + v0 * T) / (sigma * T * T)
            with np.errstate(divide='ignore', invalid='ignore'):
                base = 1.0 - n_term / (2.0 * m_term)
            return base - 0.5 * m_term, base + 0.5 * m_term, m_term

        def h(T, sign=sign):
            a, b, _ = fractions(T)
            return s0 - sign * phi * (1.0 - 2.0 * np.exp(-a * w * T)
                                      + 2.0 * np.exp(-b * w * T) - np.exp(-w * T))

        def feasible_at(T):
            a, b, m_term = fractions(T)
            tol = 1e-10
            return (m_term > 0.0) & (a >= -tol) & (b <= 1.0 + tol) & (a <= b + tol)

        # Locate every edge of the feasible set between grid points by
        # bisection on the Eq. 20 predicate, and add it to the scan, so that a
        # root just inside an edge is not stepped over.
        mask = feasible_at(grid)
        edges = []
        for i in np.flatnonzero(mask[:-1] != mask[1:]):
            lo, hi = grid[i], grid[i + 1]
            lo_ok = bool(mask[i])
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if bool(feasible_at(mid)) == lo_ok:
                    lo = mid
                else:
                    hi = mid
            edges.append(lo if lo_ok else hi)
        points = np.union1d(grid, edges)
        feasible = feasible_at(points)
        with np.errstate(over='ignore', invalid='ignore'):
            values = np.where(feasible, h(np.where(feasible, points, 1.0)), np.nan)
        root = None
        for i in range(points.size - 1):
            if not (feasible[i] and feasible[i + 1]):
                continue
            if values[i] == 0.0:
                root = points[i]
                break
            if values[i] * values[i + 1] < 0.0:
                root = brentq(lambda T: float(h(T)), points[i], points[i + 1],
                              xtol=1e-15, rtol=1e-15, maxiter=200)
                break
        if root is not None and (best is None or root < best[1]):
            best = (sign, root)
    if best is None:
        raise _duration_error(math.inf, t_max, s0, params, 'no feasible root found')
    sign, T = best
    a, b = _fractions(T, sign * theta0, sign * theta_dot0, sigma)
    return Primitive('UTB', sign, T, a, b, params.tau_max)
