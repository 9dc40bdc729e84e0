"""
The reference universal solver: slow, assumption-free, to check the fast one.

:func:`solve_universal` scans both signs over the feasible set of Eq. 20 for
the first sign change of ``S(T)`` and refines it with brentq; it uses none of
the structure :func:`hip_reflex.planning.solver.solve_primitive` relies on.
"""

import math

from hip_reflex.planning.closed_form import _fractions
from hip_reflex.planning.primitives import Primitive
from hip_reflex.planning.solver_bounds import (_capture_error, _check_params, _duration_error,
                                               _max_duration, _state_tuple)
import numpy as np
from scipy.optimize import brentq

__all__ = ['solve_universal']


def solve_universal(state, params, *, max_duration=None, n_scan=2000):
    """
    Solve by the reference universal method (docs/paper_notes.md): slow, assumption-free.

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
