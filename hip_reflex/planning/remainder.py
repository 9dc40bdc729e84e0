"""
Remainders of a running bang-bang-bang primitive, solved directly (for re-planning).

A primitive ``(sign, T, a, b)`` that has passed ``aT`` has two segments left:
``-sign u`` for ``d2``, then ``+sign u`` for ``d3``; past ``bT`` one segment
``+sign u`` for ``d3``.  Forcing a fresh three-segment primitive on such a
state puts the solver at its feasibility boundary (``a ~ 0`` or ``b ~ 1``),
where measurement noise flips it between plans of different sign and length.
Here the remainder keeps its structure and the torque level ``u`` becomes the
free unknown instead (up to the actuator limit), so that the three end
conditions ``theta = theta_dot = 0, S = 0`` can still be met:

Two segments, in the sign frame ``p = sign theta``, ``v = sign theta_dot``,
``alpha = u / J``: ``theta_dot(T) = 0`` gives ``d2 = d3 + v / alpha`` and
``theta(T) = 0`` then gives ``alpha d3^2 = p + v^2 / (2 alpha)`` (derived by
substitution), closed form for each ``u``; ``S(T) = 0`` is one equation in
``u``, solved with :func:`scipy.optimize.brentq` on a bracket found by a scan.

One segment: ``theta_dot(T) = theta(T) = 0`` alone fix ``u = J v^2 / (2 p)``
and ``d3 = -v / alpha``; ``S(T)`` is then whatever it is (it is checked).

The results are :class:`hip_reflex.planning.primitives.Primitive` objects with
``a = 0`` (two segments) or ``a = b = 0`` (one segment) and
``tau_max = u``, so :func:`hip_reflex.model.lipfm.propagate` and
:func:`hip_reflex.planning.limits.pitch_peak` apply unchanged.

"""

import math

from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import _advance
from hip_reflex.planning.primitives import Primitive
import numpy as np
from scipy.optimize import brentq

#: ``|S(T)|`` [m/s] at a scan point that counts as a root (rounding of the closed form).
_S_TOL = 1e-9

#: Relative slack of the torque-level scan beyond the actuator limit.
_LIMIT_SLACK = 2e-3

__all__ = ['FinalProfile', 'solve_final_two_level', 'solve_one_segment', 'solve_two_segments']

#: Relative rounding of ``u = J theta_dot^2 / (2 theta)`` [-]: a state that needs the
#: limit exactly (the rest of a full-torque segment) must not fail on the last bit.
_U_ROUNDING = 1e-9


def _two_durations(p, v, alpha):
    """Return ``(d2, d3)`` or None for torque level ``alpha = u / J`` (sign frame)."""
    rhs = p + v * v / (2.0 * alpha)
    if rhs < 0.0:
        return None
    d3 = math.sqrt(rhs / alpha)
    d2 = d3 + v / alpha
    if d2 < 0.0:
        return None
    return d2, d3


def _end_offset(state, params, sign, u, d2, d3):
    """``S`` at the end of ``-sign u`` for ``d2`` then ``+sign u`` for ``d3``."""
    s = _advance(state, params, -sign * u, d2)
    s = _advance(s, params, sign * u, d3)
    return params.omega * s[0] + s[1]


def _fail(message, s0, params):
    return UnrecoverableDisturbance(message, 'duration_limit', math.inf, 0.0,
                                    1.0 - abs(s0) / params.phi)


def solve_two_segments(state, params, sign, u_nominal, u_limit, *, u_min_fraction=0.3,
                       n_scan=16, max_duration=3.0, theta_max=None):
    """
    Two-segment remainder ``(-sign u, +sign u)`` ending at ``S = theta = theta_dot = 0``.

    Parameters
    ----------
    state : tuple of 4 float
        Current ``(x, x_dot, theta, theta_dot)``.
    params : LipfmParams
        Model parameters (``tau_max`` is ignored: ``u`` is the level).
    sign : int
        The running primitive's sign (its *first* segment's; the remainder
        starts with ``-sign``).
    u_nominal : float
        Preferred torque level [N m] (the plan's budget ``kappa tau_max``).
    u_limit : float
        Largest admissible level [N m] (the actuator limit).
    u_min_fraction : float
        Smallest level as a fraction of ``u_limit``.
    n_scan : int
        Scan points for the bracket of ``S(T; u) = 0``.
    max_duration : float
        Longest acceptable remainder [s].
    theta_max : float, optional
        Pitch limit [rad].  The peak of the remainder is ``p + v^2 / (2 alpha)``
        (where ``theta_dot`` crosses zero in the first segment, if ``v > 0``),
        so the limit is the lower bound ``u >= J v^2 / (2 (theta_max - p))``.
        If no level meets both the limit and ``S(T) = 0``, the posture wins:
        ``u = u_limit`` with the durations of the posture equations (``S(T)``
        is then left to the next re-plan and the LQR).

    Returns
    -------
    Primitive
        ``kind='UTB'``, ``a = 0``, ``b = d2 / T``, ``tau_max = u``; of the
        roots in the scan, the one with ``u`` closest to ``u_nominal``.

    Raises
    ------
    UnrecoverableDisturbance
        ``reason='duration_limit'`` when no level in range meets all three
        end conditions (and no pitch limit forces the posture-only plan).

    """
    p, v = sign * state[2], sign * state[3]
    s0 = params.omega * state[0] + state[1]
    u_low = u_min_fraction * u_limit
    pitch_bound = False
    if theta_max is not None and v > 0.0:
        room = theta_max - p
        u_pitch = params.inertia * v * v / (2.0 * room) if room > 0.0 else math.inf
        if u_pitch > u_low:
            u_low, pitch_bound = min(u_pitch, u_limit), True
    # The scan reaches 0.2 % beyond the limit: a remainder exactly at the limit
    # (the running plan itself) moves across it by rounding; the level is clipped.
    levels = np.linspace(u_low, u_limit * (1.0 + _LIMIT_SLACK), n_scan)
    values = []
    for u in levels:
        d = _two_durations(p, v, u / params.inertia)
        if d is None or d[0] + d[1] > max_duration:
            values.append(None)
            continue
        values.append(_end_offset(state, params, sign, u, d[0], d[1]))
    roots = [levels[i] for i, value in enumerate(values)
             if value is not None and abs(value) <= _S_TOL]
    for i in range(n_scan - 1):
        lo, hi = values[i], values[i + 1]
        if lo is None or hi is None:
            continue
        if lo == 0.0:
            roots.append(levels[i])
        elif lo * hi < 0.0:
            def residual(u):
                d2, d3 = _two_durations(p, v, u / params.inertia)
                return _end_offset(state, params, sign, u, d2, d3)
            try:
                roots.append(brentq(residual, levels[i], levels[i + 1], xtol=1e-10))
            except (ValueError, TypeError):  # a bracket end became infeasible
                continue
    if not roots and pitch_bound:
        d = _two_durations(p, v, u_limit / params.inertia)
        if d is not None:
            total = d[0] + d[1]
            b = d[0] / total if total > 0.0 else 0.0
            return Primitive._trusted('UTB', sign, total, 0.0, min(1.0, max(0.0, b)),
                                      float(u_limit))
    if not roots:
        raise _fail(f'no two-segment remainder with u in [{levels[0]:.3g}, {u_limit:.3g}] N m '
                    f'from S = {s0:.4g} m/s', s0, params)
    u = min(min(roots, key=lambda r: abs(r - u_nominal)), u_limit)
    d2, d3 = _two_durations(p, v, u / params.inertia)
    total = d2 + d3
    b = d2 / total if total > 0.0 else 0.0
    return Primitive._trusted('UTB', sign, total, 0.0, min(1.0, max(0.0, b)), float(u))


def solve_one_segment(state, params, sign, u_limit, *, s_tolerance, max_duration=1.0):
    """
    One-segment remainder ``+sign u`` for ``d3`` that ends upright (``theta = theta_dot = 0``).

    ``u = J v^2 / (2 p)``, ``d3 = -v J / u`` in the sign frame (needs
    ``v < 0 < p``); the end ``|S|`` must be within ``s_tolerance``.

    Returns
    -------
    Primitive
        ``a = b = 0``, ``tau_max = u``.

    Raises
    ------
    UnrecoverableDisturbance
        ``reason='duration_limit'`` if the posture cannot be met by one
        segment of this sign within ``u_limit``, or ``|S(T)| > s_tolerance``.

    """
    p, v = sign * state[2], sign * state[3]
    s0 = params.omega * state[0] + state[1]
    if not (v < 0.0 < p):
        raise _fail(f'one segment of sign {sign} cannot bring theta={state[2]:.4g}, '
                    f'theta_dot={state[3]:.4g} to rest', s0, params)
    u = params.inertia * v * v / (2.0 * p)
    if u > u_limit * (1.0 + _U_ROUNDING):
        raise _fail(f'one-segment remainder needs u = {u:.4g} > {u_limit:.4g} N m', s0, params)
    u = min(u, u_limit)  # a state on the limit (to rounding) is met by the limit itself
    d3 = -v * params.inertia / u
    if d3 > max_duration:
        raise _fail(f'one-segment remainder needs {d3:.4g} s', s0, params)
    s = _advance(state, params, sign * u, d3)
    s_end = params.omega * s[0] + s[1]
    if abs(s_end) > s_tolerance:
        raise _fail(f'one-segment remainder ends at S = {s_end:.4g} m/s', s0, params)
    return Primitive._trusted('UTB', sign, d3, 0.0, 0.0, float(u))


class FinalProfile:
    """
    Last segment split into two torque levels of the same sign (see :func:`solve_final_two_level`).

    Has the parts of :class:`hip_reflex.planning.primitives.Primitive` the followers,
    :func:`hip_reflex.model.lipfm.propagate` and the limits use: ``segments()``,
    ``switch_times()`` (``(0, 0, T)``: one remaining phase), ``torque(t)``
    and ``kind, sign, T, a, b, tau_max``.
    """

    kind = 'UTB'
    a = 0.0
    b = 0.0

    def __init__(self, sign, half, tau_first, tau_second):
        self.sign = sign
        self.T = 2.0 * half
        self._pieces = ((half, tau_first), (half, tau_second))
        self.tau_max = max(abs(tau_first), abs(tau_second))

    def segments(self):
        """Return ``((T/2, tau_1), (T/2, tau_2))`` [s], [N m]."""
        return self._pieces

    def switch_times(self):
        """Return ``(0, 0, T)``: the whole profile is the last phase."""
        return 0.0, 0.0, self.T

    def torque(self, t):
        """Torque [N m] at time ``t`` [s] (zero outside ``[0, T)``)."""
        if t < 0.0 or t >= self.T:
            return 0.0
        return self._pieces[0][1] if t < self._pieces[0][0] else self._pieces[1][1]

    def __repr__(self):
        """Show the two levels."""
        return (f'FinalProfile(sign={self.sign}, T={self.T!r}, '
                f'tau=({self._pieces[0][1]!r}, {self._pieces[1][1]!r}))')


def _final_levels(p, v, half):
    """Return ``(alpha_1, alpha_2)`` of the two halves that end upright (sign frame)."""
    alpha1 = -(p + 1.5 * v * half) / (half * half)
    return alpha1, -v / half - alpha1


def solve_final_two_level(state, params, sign, t_guess, u_limit, *, n_scan=24):
    """
    Last-segment remainder with two torque levels that meets all three end conditions.

    One segment cannot meet ``theta = theta_dot = 0`` and ``S = 0`` (two
    unknowns, three equations); two halves of length ``h = T/2`` with levels
    ``u1, u2`` (sign frame) can: the posture fixes them linearly,
    ``alpha1 h^2 = -(p + 3 v h / 2)``, ``alpha2 = -v / h - alpha1``
    (``alpha = u / J``, from ``theta_dot(T) = theta(T) = 0``), and
    ``S(T) = 0`` is one equation in ``T`` (scan on ``[0.3, 2] t_guess``,
    :func:`scipy.optimize.brentq`; the root nearest ``t_guess``).  Both
    levels must have the running sign and stay within ``u_limit``.

    Returns
    -------
    FinalProfile

    Raises
    ------
    UnrecoverableDisturbance
        ``reason='duration_limit'`` if no such root exists.

    """
    p, v = sign * state[2], sign * state[3]
    s0 = params.omega * state[0] + state[1]
    inertia = params.inertia

    def residual(total):
        half = 0.5 * total
        a1, a2 = _final_levels(p, v, half)
        u1, u2 = a1 * inertia, a2 * inertia
        s = _advance(state, params, sign * u1, half)
        s = _advance(s, params, sign * u2, half)
        return params.omega * s[0] + s[1], u1, u2

    if not t_guess > 0.0:
        raise _fail('final remainder needs a positive duration guess', s0, params)
    grid = np.linspace(0.3 * t_guess, 2.0 * t_guess, n_scan)
    values = []
    for total in grid:
        res, u1, u2 = residual(total)
        ok = 0.0 <= u1 <= u_limit and 0.0 <= u2 <= u_limit
        values.append(res if ok else None)
    roots = [grid[i] for i, value in enumerate(values)
             if value is not None and abs(value) <= _S_TOL]
    for i in range(n_scan - 1):
        lo, hi = values[i], values[i + 1]
        if lo is None or hi is None:
            continue
        if lo == 0.0:
            roots.append(grid[i])
        elif lo * hi < 0.0:
            roots.append(brentq(lambda total: residual(total)[0], grid[i], grid[i + 1],
                                xtol=1e-9))
    roots = [r for r in roots if all(0.0 <= u <= u_limit for u in residual(r)[1:])]
    if not roots:
        raise _fail(f'no two-level final remainder near {t_guess:.3g} s', s0, params)
    total = min(roots, key=lambda r: abs(r - t_guess))
    _, u1, u2 = residual(total)
    return FinalProfile(sign, 0.5 * total, sign * u1, sign * u2)
