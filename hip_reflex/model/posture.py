"""
Minimum-time posture recovery: the quantities Table 1 and the solver share.

Restoring the trunk (theta, theta_dot) -> (0, 0) with ``|theta_ddot| <= sigma``
is the time-optimal double-integrator problem.  Its optimum is a bang-bang
whose first torque is ``-p * tau_max``, with the *posture sign*

    p = sign(theta0 + theta_dot0 |theta_dot0| / (2 sigma))    (stopping pitch)

(and ``p = sign(theta_dot0)`` on the switching curve, where the optimum is a
single bang), and whose duration is

    T_min = (p theta_dot0 + sqrt(2 theta_dot0^2 + 4 sigma p theta0)) / sigma.

This is the paper's Eq. (28) when theta0 and theta_dot0 have the same sign
(the paper's ``|theta_dot0|`` is ``p theta_dot0`` in general).  No primitive
of either sign can restore the posture faster, and (docs/paper_notes.md)
every ``T >= T_min`` is feasible (``0 <= a <= b <= 1``) for both signs; at
``T_min`` the sign-``p`` primitive has ``(a, b) = (0, lambda)`` and the
sign-``-p`` one ``(lambda, 1)``: the same bang-bang, with

    lambda = 1/2 + p theta_dot0 / (2 sigma T_min)          (cf. paper Eq. 26).

"""

import math

__all__ = ['posture_sign', 'posture_t_min', 'posture_lambda', 'offset_gap']


def posture_sign(theta0, theta_dot0, sigma):
    """
    Posture sign ``p`` in {-1, 0, +1} (0 only for an upright, resting trunk).

    Parameters
    ----------
    theta0 : float
        Trunk pitch [rad].
    theta_dot0 : float
        Trunk pitch rate [rad/s].
    sigma : float
        Maximum angular acceleration ``tau_max / J`` [rad/s^2].

    Returns
    -------
    int
        ``sign(theta0 + theta_dot0 |theta_dot0| / (2 sigma))``, or
        ``sign(theta_dot0)`` when that is zero.

    """
    stop = theta0 + theta_dot0 * abs(theta_dot0) / (2.0 * sigma)
    if stop > 0.0:
        return 1
    if stop < 0.0:
        return -1
    if theta_dot0 > 0.0:
        return 1
    if theta_dot0 < 0.0:
        return -1
    return 0


def posture_t_min(theta0, theta_dot0, sigma, p=None):
    """
    Minimum duration ``T_min`` [s] of any posture-restoring primitive.

    ``T_min = (p theta_dot0 + sqrt(2 theta_dot0^2 + 4 sigma p theta0)) / sigma``
    (paper Eq. 24/27/28, corrected; see the module docstring).

    Parameters
    ----------
    theta0, theta_dot0, sigma : float
        As in :func:`posture_sign`.
    p : int, optional
        Posture sign if already known.

    Returns
    -------
    float
        ``T_min >= 0``.

    """
    if p is None:
        p = posture_sign(theta0, theta_dot0, sigma)
    if p == 0:
        return 0.0
    radicand = 2.0 * theta_dot0 * theta_dot0 + 4.0 * sigma * p * theta0
    return max(0.0, (p * theta_dot0 + math.sqrt(max(radicand, 0.0))) / sigma)


def posture_lambda(theta0, theta_dot0, sigma, p=None, t_min=None):
    """
    Switching fraction ``lambda`` of the bang-bang at ``T_min``.

    ``lambda = 1/2 + p theta_dot0 / (2 sigma T_min)`` in [0, 1]: the sign-``p``
    primitive at ``T_min`` has ``(a, b) = (0, lambda)``.  (The paper's Eq. 26
    prints ``(theta_dot0 + R) / (theta_dot0 + 2R)``, which is wrong unless
    ``theta_dot0 = 0``; see docs/paper_notes.md.)

    Returns
    -------
    float
        ``lambda``; ``0.5`` for an upright resting trunk.

    """
    if p is None:
        p = posture_sign(theta0, theta_dot0, sigma)
    if t_min is None:
        t_min = posture_t_min(theta0, theta_dot0, sigma, p)
    if p == 0 or t_min <= 0.0:
        return 0.5
    return min(1.0, max(0.0, 0.5 + p * theta_dot0 / (2.0 * sigma * t_min)))


def offset_gap(omega, t_min, lam):
    """
    ``G = 1 - 2 exp(-omega lambda T_min) + exp(-omega T_min)`` (Table 1's bracket).

    The sign-``p`` primitive at ``T_min`` leaves ``S(T_min) e^{-omega T_min} =
    S0 + p Phi G``; hence (Table 1) the solver's sign is ``p`` iff
    ``p S0 >= -Phi G``.

    Returns
    -------
    float
        ``G`` [-]; ``>= 0`` when ``lambda >= 1/2`` (``p theta_dot0 >= 0``); it can
        be negative only when the trunk already swings back (``lambda < 1/2``).

    """
    return 1.0 - 2.0 * math.exp(-omega * lam * t_min) + math.exp(-omega * t_min)
