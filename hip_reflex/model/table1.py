"""
Table 1 of the paper, reconstructed: eight disturbance cases and the primitive's sign.

Two signs classify a state: the *horizontal disturbance* ``h = sign(S0)``
(the stable offset, Eq. 8, decides where the CoM is heading; ``x0`` and
``x_dot0`` of different signs are classified by their sum ``S0``) and the
*posture sign* ``p`` of :func:`hip_reflex.model.posture.posture_sign` (the sign of
the pitch at which a maximal deceleration would stop the trunk; it is
``sign(theta0)`` when ``theta0`` and ``theta_dot0`` agree, and
``sign(theta_dot0)`` when ``theta0 = 0``).

The primitive's sign is ``p`` iff ``p S0 >= -Phi G`` with
``G = 1 - 2 e^{-omega lambda T_min} + e^{-omega T_min}``
(:func:`hip_reflex.model.posture.offset_gap`), else ``-p``; for ``p = 0`` it is
``h`` (STB).  ``G >= 0`` when ``p theta_dot0 >= 0``, so with the paper's
assumption (theta0, theta_dot0 of one sign) the same-sign cases 1 and 8 never
split, and the rule reduces to the paper's table:

====  ====  ====  ======================  ====  ==============
case  h     p     condition               sgn   (a, b) at T_min
====  ====  ====  ======================  ====  ==============
1     +1    +1    (always, if G >= 0)     +1    (0, lambda)
2     +1    0                             +1    STB (1/4, 3/4)
3     +1    -1    S0 >  Phi G             +1    (lambda, 1)
4     +1    -1    S0 <= Phi G             -1    (0, lambda)
5     -1    +1    S0 >= -Phi G            +1    (0, lambda)
6     -1    +1    S0 <  -Phi G            -1    (lambda, 1)
7     -1    0                             -1    STB (1/4, 3/4)
8     -1    -1    (always, if G >= 0)     -1    (0, lambda)
====  ====  ====  ======================  ====  ==============

``S0 = 0`` (pure posture disturbance, ATB) is filed with the same-sign case
(1 or 8); an undisturbed state is case 0.  docs/paper_notes.md has the
derivation and the differences from the printed table.

"""

from dataclasses import dataclass
from typing import Optional, Tuple

from hip_reflex import _checks
from hip_reflex.errors import InvalidParameter
from hip_reflex.model.lipfm import as_state, LipfmParams
from hip_reflex.model.posture import offset_gap, posture_lambda, posture_sign, posture_t_min

__all__ = ['Disturbance', 'classify_disturbance', 'kind_for']


@dataclass(frozen=True)
class Disturbance:
    """
    Classification of a disturbed state (Table 1).

    Attributes
    ----------
    case : int
        Table 1 case 1-8 (0: no disturbance).
    kind : str or None
        ``'STB'`` (posture undisturbed), ``'ATB'`` (``S0 = 0``), ``'UTB'``
        (both), ``None`` for case 0.
    sign : int
        The primitive's sign (agrees with the universal solver).
    paper_sign : int
        The sign the printed table gives (``p`` in cases 1 and 8 even where
        ``G < 0``); differs from ``sign`` only there.
    recoverable : bool
        ``|S0| < Phi`` (Eq. 13); the solver may still reject the state for
        its duration, pitch or friction limits.
    margin : float
        ``1 - |S0| / Phi``.
    stable_offset : float
        ``S0`` [m/s].
    horizontal_sign, posture_sign : int
        ``h`` and ``p`` in {-1, 0, +1}.
    t_min : float
        Minimum posture-recovery duration [s].
    lam : float
        ``lambda`` [-].
    offset_threshold : float
        ``-p Phi G`` [m/s]: the sign is ``p`` iff ``p (S0 - offset_threshold) >= 0``.
    ab_at_t_min : tuple of float
        ``(a, b)`` of the chosen sign's primitive at ``T_min``.

    """

    case: int
    kind: Optional[str]
    sign: int
    paper_sign: int
    recoverable: bool
    margin: float
    stable_offset: float  # [m/s]
    horizontal_sign: int
    posture_sign: int
    t_min: float  # [s]
    lam: float
    offset_threshold: float  # [m/s]
    ab_at_t_min: Tuple[float, float]


def _sign(value, tol):
    if value > tol:
        return 1
    if value < -tol:
        return -1
    return 0


def kind_for(s0, theta0, theta_dot0, offset_tol=0.0, theta_tol=0.0, theta_dot_tol=0.0):
    """
    Primitive kind for ``solve_primitive(kind='auto')``: STB, ATB or UTB.

    ``'STB'`` if ``|theta0| <= theta_tol`` and ``|theta_dot0| <= theta_dot_tol``,
    else ``'ATB'`` if ``|S0| <= offset_tol``, else ``'UTB'``.

    """
    if abs(theta0) <= theta_tol and abs(theta_dot0) <= theta_dot_tol:
        return 'STB'
    if abs(s0) <= offset_tol:
        return 'ATB'
    return 'UTB'


def classify_disturbance(state, params, *, offset_tol=0.0, theta_tol=0.0, theta_dot_tol=0.0):
    """
    Classify a disturbed state by Table 1 (reconstructed, see module docstring).

    Parameters
    ----------
    state : LipfmState or sequence of 4 floats
        ``[x, x_dot, theta, theta_dot]`` after the push.
    params : LipfmParams
        Model parameters.
    offset_tol : float, optional
        ``|S0|`` [m/s] at or below which the horizontal motion counts as undisturbed.
    theta_tol, theta_dot_tol : float, optional
        ``|theta0|`` [rad] and ``|theta_dot0|`` [rad/s] at or below which
        (both) the posture counts as undisturbed.

    Returns
    -------
    Disturbance
        Case, kind, sign, recoverability and margin.

    """
    state = as_state(state)
    if not isinstance(params, LipfmParams):
        raise InvalidParameter(f'params must be a LipfmParams, got {params!r}')
    offset_tol = _checks.real('offset_tol', offset_tol, InvalidParameter, nonnegative=True)
    theta_tol = _checks.real('theta_tol', theta_tol, InvalidParameter, nonnegative=True)
    theta_dot_tol = _checks.real('theta_dot_tol', theta_dot_tol, InvalidParameter,
                                 nonnegative=True)
    w, sigma, phi = params.omega, params.sigma, params.phi
    s0 = w * state.x + state.x_dot
    theta0, theta_dot0 = state.theta, state.theta_dot
    margin = 1.0 - abs(s0) / phi
    recoverable = abs(s0) < phi
    h = _sign(s0, offset_tol)
    posture_zero = abs(theta0) <= theta_tol and abs(theta_dot0) <= theta_dot_tol
    p = 0 if posture_zero else posture_sign(theta0, theta_dot0, sigma)
    kind = kind_for(s0, theta0, theta_dot0, offset_tol, theta_tol, theta_dot_tol)
    if p == 0:
        if h == 0:
            return Disturbance(0, None, 1, 1, recoverable, margin, s0, 0, 0, 0.0, 0.5, 0.0,
                               (0.25, 0.75))
        case = 2 if h > 0 else 7
        return Disturbance(case, 'STB', h, h, recoverable, margin, s0, h, 0, 0.0, 0.5, 0.0,
                           (0.25, 0.75))
    t_min = posture_t_min(theta0, theta_dot0, sigma, p)
    lam = posture_lambda(theta0, theta_dot0, sigma, p, t_min)
    gap = offset_gap(w, t_min, lam)
    sign = p if p * s0 >= -phi * gap else -p
    h_case = p if h == 0 else h
    if h_case == p:
        case = 1 if p > 0 else 8
        paper_sign = p
    elif h_case > 0:
        case = 3 if sign > 0 else 4
        paper_sign = sign
    else:
        case = 5 if sign > 0 else 6
        paper_sign = sign
    ab = (0.0, lam) if sign == p else (lam, 1.0)
    return Disturbance(case, kind, sign, paper_sign, recoverable, margin, s0, h, p, t_min, lam,
                       -p * phi * gap, ab)
