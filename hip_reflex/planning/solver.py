"""
Solve the hip-torque primitive that restores balance and posture (paper section 4).

For a sign ``sgn`` and duration ``T``, the bang-bang-bang primitive
(:mod:`hip_reflex.planning.primitives`) leaves (paper Eqs. 17, 19, 34; docs/paper_notes.md)::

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

This module checks the request and applies Table 1 and the limits; the
mathematics lives in :mod:`hip_reflex.planning.closed_form` (segment
durations, switching fractions, STB and Pratt durations),
:mod:`hip_reflex.planning.utb` (the sign rule and the Newton root),
:mod:`hip_reflex.planning.universal` (the reference) and
:mod:`hip_reflex.planning.solver_bounds` (input checks, the duration bound,
the refusals); their public names are importable from here too.

"""

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter, InvalidState, UnrecoverableDisturbance
from hip_reflex.model.table1 import kind_for
from hip_reflex.planning.closed_form import pratt_duration, stb_duration, switch_fractions
from hip_reflex.planning.limits import friction_peak, pitch_peak
from hip_reflex.planning.primitives import Primitive
from hip_reflex.planning.solver_bounds import (_check_params, _duration_error, _max_duration,
                                               _state_tuple, default_max_duration,
                                               DEFAULT_MAX_GROWTH)
from hip_reflex.planning.universal import solve_universal
from hip_reflex.planning.utb import _solve_utb

__all__ = ['DEFAULT_MAX_GROWTH', 'SOLVER_KINDS', 'default_max_duration', 'solve_primitive',
           'solve_universal', 'stb_duration', 'pratt_duration', 'switch_fractions']

#: Accepted ``kind`` values of :func:`solve_primitive`.
SOLVER_KINDS = ('STB', 'ATB', 'UTB', 'PRATT', 'auto')

#: Posture (rad, rad/s) and offset (m/s) magnitudes that STB / ATB treat as zero.
ZERO_TOL = 1.0e-12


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
