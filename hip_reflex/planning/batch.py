"""
Vectorised UTB solve over many states (capture maps, sweeps).

The same mathematics as :func:`hip_reflex.planning.solver.solve_primitive` with
``kind='UTB'`` (posture sign, ``T_min``, the Table 1 sign rule, a bracketed
Newton iteration on ``h(T) = c - g(T)``), written on numpy arrays: every
iteration updates all states that have not converged yet.  The pitch and
friction limits are not applied here (use :mod:`hip_reflex.planning.limits` per state).

"""

from dataclasses import dataclass

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter, InvalidState
from hip_reflex.model.lipfm import LipfmParams
from hip_reflex.planning.solver import default_max_duration
import numpy as np

__all__ = ['BatchSolution', 'REASON_CODES', 'solve_primitives_batch']

#: ``BatchSolution.reason`` values: 0 solved, 1 ``|S0| >= Phi``, 2 no root within ``max_duration``.
REASON_CODES = {0: 'ok', 1: 'capture_limit', 2: 'duration_limit'}

_MAX_ITER = 100
_H_TOL = 1e-16
_T_RTOL = 1e-14


@dataclass(frozen=True)
class BatchSolution:
    """
    Result of :func:`solve_primitives_batch`; every array has shape ``(N,)``.

    Attributes
    ----------
    T : numpy.ndarray
        Durations [s] (NaN where not recoverable).
    a, b : numpy.ndarray
        Switching fractions (NaN where not recoverable).
    sign : numpy.ndarray
        First-segment sign, int8 in {-1, +1} (0 where not recoverable).
    recoverable : numpy.ndarray
        Boolean mask of solved states.
    reason : numpy.ndarray
        int8 codes of :data:`REASON_CODES`.
    stable_offset : numpy.ndarray
        ``S0`` [m/s].

    """

    T: np.ndarray
    a: np.ndarray
    b: np.ndarray
    sign: np.ndarray
    recoverable: np.ndarray
    reason: np.ndarray
    stable_offset: np.ndarray


def _residual(T, c, u0, v0, w, sigma):
    """Vectorised ``h = c - g(T)``, ``dh/dT`` and the durations ``(t1, t2)``."""
    t2 = 0.5 * T + (0.5 / sigma) * v0
    p_term = 0.5 * T * T + (u0 + v0 * T) * (1.0 / sigma)
    degenerate = t2 <= 1e-300
    if degenerate.any():  # a vanishing middle segment: t1 = 0, k -> 2
        safe_t2 = np.where(degenerate, 1.0, t2)
        ratio = p_term / safe_t2
        k = np.where(degenerate, 2.0, ratio / safe_t2)
        t1 = np.where(degenerate, 0.0, T - 0.5 * t2 - 0.5 * ratio)
    else:
        ratio = p_term / t2
        k = ratio / t2
        t1 = T - 0.5 * t2 - 0.5 * ratio
    t2 = np.minimum(np.maximum(t2, 0.0), T)
    t1 = np.minimum(np.maximum(t1, 0.0), T - t2)
    e1 = np.exp(-w * t1)
    e12 = np.exp(-w * (t1 + t2))
    e_t = np.exp(-w * T)
    g = 1.0 - 2.0 * e1 + 2.0 * e12 - e_t
    dg = w * (0.5 * (k - 1.0) * e1 - 0.5 * (1.0 + k) * e12 + e_t)
    return c - g, -dg, t1, t2


def solve_primitives_batch(states, params, *, max_duration=None):
    """
    Solve the UTB primitive for each row of ``states``.

    Parameters
    ----------
    states : array_like, shape (N, 4)
        Rows ``[x, x_dot, theta, theta_dot]``.
    params : LipfmParams
        Model parameters.
    max_duration : float, optional
        As in :func:`hip_reflex.planning.solver.solve_primitive`.

    Returns
    -------
    BatchSolution
        ``T``, ``a``, ``b``, ``sign``, the ``recoverable`` mask and reason codes.

    Raises
    ------
    InvalidState
        If ``states`` is not an (N, 4) array of finite numbers.
    InvalidParameter
        For bad ``params`` or ``max_duration``.

    """
    arr = _checks.finite_array('states', states, InvalidState, shape_tail=(4,))
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    if max_duration is None:
        t_max = default_max_duration(params)
    else:
        t_max = _checks.real('max_duration', max_duration, InvalidParameter, positive=True)
    w, sigma, phi = params.omega, params.sigma, params.phi
    x, x_dot, theta, theta_dot = arr.T
    s0 = w * x + x_dot
    n = arr.shape[0]

    # Posture sign, T_min and lambda (hip_reflex.model.posture).
    stop = theta + theta_dot * np.abs(theta_dot) / (2.0 * sigma)
    p = np.where(stop != 0.0, np.sign(stop), np.sign(theta_dot))
    radicand = np.maximum(2.0 * theta_dot ** 2 + 4.0 * sigma * p * theta, 0.0)
    t_min = np.where(p != 0.0, np.maximum((p * theta_dot + np.sqrt(radicand)) / sigma, 0.0), 0.0)
    with np.errstate(divide='ignore', invalid='ignore'):
        lam = np.where(t_min > 0.0, np.clip(0.5 + p * theta_dot / (2.0 * sigma * t_min), 0, 1),
                       0.5)
    gap = 1.0 - 2.0 * np.exp(-w * lam * t_min) + np.exp(-w * t_min)
    sign = np.where(p == 0.0, np.where(s0 >= 0.0, 1.0, -1.0),
                    np.where(p * s0 >= -phi * gap, p, -p))
    c = sign * s0 / phi
    u0 = sign * theta
    v0 = sign * theta_dot
    # h(T_min): -G for sign p, +G for -p; 0 for p = 0 (g(0) = 0).
    h_lo = np.where(p == 0.0, c, np.where(sign == p, c + gap, c - gap))

    reason = np.zeros(n, dtype=np.int8)
    reason[np.abs(s0) >= phi] = 1
    too_long = (reason == 0) & (t_min > t_max)
    reason[too_long] = 2
    ok = reason == 0

    T = np.where(ok, t_min, np.nan)
    at_min = ok & (h_lo == 0.0)
    idx = np.flatnonzero(ok & ~at_min)
    lo = t_min[idx].copy()
    hi = np.full(idx.size, t_max)
    # Initial guess as in the scalar solver: the STB duration for c > 0 (Newton
    # on 2 w^3 - w^4 = c from w = c^(1/3), monotone), if it lies in the bracket.
    cc = np.clip(c[idx], 1e-300, 1.0 - 1e-16)
    z = np.cbrt(cc)
    for _ in range(6):
        z -= (z * z * z * (2.0 - z) - cc) / (2.0 * z * z * (3.0 - 2.0 * z))
    stb = -4.0 * np.log1p(-np.clip(z, 0.0, 1.0 - 1e-16)) / w
    inside = (c[idx] > 0.0) & (stb > lo) & (stb < hi)
    cur = np.where(inside, stb, lo + 0.125 * (hi - lo))
    ci, ui, vi = c[idx], u0[idx], v0[idx]
    pos = np.arange(idx.size)
    results = np.empty(idx.size)
    for _ in range(_MAX_ITER):
        if pos.size == 0:
            break
        h, dh, _, _ = _residual(cur, ci, ui, vi, w, sigma)
        above = h > 0.0
        lo = np.where(above, cur, lo)
        hi = np.where(above, hi, cur)
        with np.errstate(divide='ignore', invalid='ignore'):
            nxt = cur - h / dh
        bisect = ~((dh < 0.0) & (nxt > lo) & (nxt < hi))
        if bisect.any():
            nxt[bisect] = 0.5 * (lo[bisect] + hi[bisect])
        small_h = np.abs(h) <= _H_TOL
        finished = small_h | (np.abs(nxt - cur) <= _T_RTOL * cur) | (hi - lo <= _T_RTOL * hi)
        if finished.any():
            results[pos[finished]] = np.where(small_h[finished], cur[finished], nxt[finished])
            keep = ~finished
            pos, cur, lo, hi = pos[keep], nxt[keep], lo[keep], hi[keep]
            ci, ui, vi = ci[keep], ui[keep], vi[keep]
        else:
            cur = nxt
    if pos.size:
        results[pos] = cur
    T[idx] = results
    # Without a root in [T_min, T_max], h stays > 0 and the bracket closes on
    # T_max: check h(T_max) only for those states.
    near_end = idx[results >= t_max * (1.0 - 1e-9)]
    if near_end.size:
        h_end = _residual(np.full(near_end.size, t_max), c[near_end], u0[near_end],
                          v0[near_end], w, sigma)[0]
        failed = near_end[h_end > 0.0]
        reason[failed] = 2
        ok[failed] = False
        T[failed] = np.nan
    good = np.flatnonzero(ok)
    _, _, t1, t2 = _residual(T[good], c[good], u0[good], v0[good], w, sigma)
    a = np.full(n, np.nan)
    b = np.full(n, np.nan)
    with np.errstate(divide='ignore', invalid='ignore'):
        a_good = np.where(T[good] > 0.0, np.clip(t1 / T[good], 0.0, 1.0), 0.25)
        b_good = np.where(T[good] > 0.0, np.clip((t1 + t2) / T[good], a_good, 1.0), 0.75)
    a[good] = a_good
    b[good] = b_good
    return BatchSolution(T=T, a=a, b=b, sign=np.where(ok, sign, 0).astype(np.int8),
                         recoverable=ok, reason=reason, stable_offset=s0)
