"""
Planar forward kinematics of the biped's leg and its whole-robot CoM.

Conventions (``docs/conventions.md``): world x forward, z up; trunk pitch
``theta`` about +y; absolute link angles from world -z about +y,
``phi_thigh = theta + q_hip`` and ``phi_shank = theta + q_hip + q_knee``; a
link of length ``l`` at angle ``phi`` goes from its top to its bottom by
``(-l sin phi, -l cos phi)``.  The hip joint is at the trunk CoM, link CoMs
are at mid-link, and both legs move alike (give the average of the two legs).

Whole-robot CoM relative to the foot centre.  With ``u(phi) = (sin, cos)``,
``M`` the whole-robot mass and ``n`` legs of thigh mass ``m1`` and shank mass
``m2``, the CoM relative to the hip is ``-(c1 u(phi1) + c2 u(phi2))`` with
``c1 = n (m1/2 + m2) l1 / M`` and ``c2 = n m2 l2 / (2 M)``, and the foot is at
``-(l1 u(phi1) + l2 u(phi2))``.  So the CoM relative to the foot is a two-link
chain with the *effective* lengths ``L1 = l1 - c1`` and ``L2 = l2 - c2``::

    x = L1 sin(phi1) + L2 sin(phi2),   z = L1 cos(phi1) + L2 cos(phi2)

and its velocity through the Jacobian with respect to (theta, q_hip, q_knee)::

    x_dot = z (theta_dot + qd_hip) + L2 cos(phi2) qd_knee
    z_dot = -x (theta_dot + qd_hip) - L2 sin(phi2) qd_knee

The functions use plain ``math`` on floats (fast for a 1 kHz tick); given
numpy arrays for the angles (or rates) they broadcast with numpy instead.
"""

import math
from typing import NamedTuple, Tuple

from hip_reflex.model.robot_model import RobotModel
import numpy as np


def _trig(*values):
    """Return (sin, cos) of math for scalars, of numpy if any value is an array."""
    for value in values:
        if isinstance(value, np.ndarray):
            return np.sin, np.cos
    return math.sin, math.cos


class CoMState(NamedTuple):
    """Whole-robot CoM relative to the stance foot centre (world axes)."""

    x: float  # [m] horizontal, CoM minus foot centre
    z: float  # [m] vertical, CoM minus foot centre
    x_dot: float  # [m/s]
    z_dot: float  # [m/s]


class LegPoints(NamedTuple):
    """Knee and foot-centre positions relative to the hip (world axes) [m]."""

    knee_x: float
    knee_z: float
    foot_x: float
    foot_z: float


def effective_lengths(model: RobotModel) -> Tuple[float, float]:
    """
    Return the effective link lengths (L1, L2) of the foot-to-CoM chain [m].

    ``L1 = l1 - n (m1/2 + m2) l1 / M``, ``L2 = l2 - n m2 l2 / (2 M)``
    (module docstring).
    """
    total = model.total_mass
    n = model.leg_count
    c1 = n * (0.5 * model.thigh_mass + model.shank_mass) * model.thigh_length / total
    c2 = n * 0.5 * model.shank_mass * model.shank_length / total
    return model.thigh_length - c1, model.shank_length - c2


def leg_points(model: RobotModel, theta: float, q_hip: float, q_knee: float) -> LegPoints:
    """
    Return knee and foot centre relative to the hip, in world axes [m].

    ``knee = hip + l1 (-sin phi1, -cos phi1)``,
    ``foot = knee + l2 (-sin phi2, -cos phi2)``.
    """
    sin, cos = _trig(theta, q_hip, q_knee)
    phi1 = theta + q_hip
    phi2 = phi1 + q_knee
    knee_x = -model.thigh_length * sin(phi1)
    knee_z = -model.thigh_length * cos(phi1)
    return LegPoints(knee_x, knee_z,
                     knee_x - model.shank_length * sin(phi2),
                     knee_z - model.shank_length * cos(phi2))


def com_position(model: RobotModel, theta: float, q_hip: float,
                 q_knee: float) -> Tuple[float, float]:
    """Return the whole-robot CoM (x, z) relative to the foot centre [m]."""
    sin, cos = _trig(theta, q_hip, q_knee)
    big_l1, big_l2 = effective_lengths(model)
    phi1 = theta + q_hip
    phi2 = phi1 + q_knee
    return (big_l1 * sin(phi1) + big_l2 * sin(phi2),
            big_l1 * cos(phi1) + big_l2 * cos(phi2))


def com_jacobian(model: RobotModel, theta: float, q_hip: float,
                 q_knee: float) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]:
    """
    Return d(x, z)/d(theta, q_hip, q_knee) of the CoM relative to the foot.

    Returns
    -------
    ((dx/dtheta, dx/dq_hip, dx/dq_knee), (dz/dtheta, dz/dq_hip, dz/dq_knee))

    """
    sin, cos = _trig(theta, q_hip, q_knee)
    big_l1, big_l2 = effective_lengths(model)
    phi1 = theta + q_hip
    phi2 = phi1 + q_knee
    s2 = big_l2 * sin(phi2)
    c2 = big_l2 * cos(phi2)
    x = big_l1 * sin(phi1) + s2
    z = big_l1 * cos(phi1) + c2
    return (z, z, c2), (-x, -x, -s2)


def com_state(model: RobotModel, theta: float, theta_dot: float, q_hip: float,
              q_knee: float, qd_hip: float, qd_knee: float,
              rolling_foot: bool = False) -> CoMState:
    """
    Return the whole-robot CoM position and velocity relative to the foot centre.

    With ``rolling_foot`` the returned ``x_dot`` is instead the CoM's *world*
    horizontal velocity for a foot sphere rolling without slipping: the foot
    centre then moves at ``r phi2_dot`` (``r`` the foot radius), so
    ``x_dot_world = d(x)/dt + r (theta_dot + qd_hip + qd_knee)``.  That is the
    velocity in Newton's law ``M x_ddot = F_x`` (and in the capture point);
    ``z_dot`` is unchanged (the foot centre stays at height ``r``).

    Parameters
    ----------
    model : RobotModel
        The robot.
    theta, theta_dot : float
        Trunk pitch [rad] and pitch rate [rad/s].
    q_hip, q_knee : float
        Hip and knee angles [rad] (average of the legs).
    qd_hip, qd_knee : float
        Their rates [rad/s].
    rolling_foot : bool
        Return the world CoM velocity of a rolling foot sphere as ``x_dot``.

    """
    sin, cos = _trig(theta, theta_dot, q_hip, q_knee, qd_hip, qd_knee)
    big_l1, big_l2 = effective_lengths(model)
    phi1 = theta + q_hip
    phi2 = phi1 + q_knee
    s2 = big_l2 * sin(phi2)
    c2 = big_l2 * cos(phi2)
    x = big_l1 * sin(phi1) + s2
    z = big_l1 * cos(phi1) + c2
    rate1 = theta_dot + qd_hip
    x_dot = z * rate1 + c2 * qd_knee
    if rolling_foot:
        x_dot += model.foot_radius * (rate1 + qd_knee)
    return CoMState(x, z, x_dot, -x * rate1 - s2 * qd_knee)


def com_height_above_ground(model: RobotModel, z_relative_to_foot: float) -> float:
    """
    Return the CoM height above the ground [m] from its height above the foot centre.

    The foot centre is one foot radius above the ground.
    """
    return z_relative_to_foot + model.foot_radius


def standing_pose(model: RobotModel, com_height: float = None,
                  pitch: float = 0.0) -> Tuple[float, float]:
    """
    Return (q_hip, q_knee) [rad] that put the CoM over the foot at a height.

    Closed-form inverse kinematics of the effective chain (module docstring):
    the CoM relative to the foot centre is ``(0, h)`` with
    ``h = com_height - foot_radius``; the knee bends forward (``q_knee > 0``).
    ``cos(q_knee) = (h^2 - L1^2 - L2^2) / (2 L1 L2)`` and
    ``phi1 = -atan2(L2 sin q_knee, L1 + L2 cos q_knee)``, ``q_hip = phi1 - pitch``.

    Parameters
    ----------
    model : RobotModel
        The robot.
    com_height : float, optional
        Whole-robot CoM height above the *ground* [m]; default
        ``model.com_height`` (the LIPFM z0).
    pitch : float
        Trunk pitch [rad].

    Raises
    ------
    ValueError
        If the height is not finite or not strictly inside the reach of the
        effective chain (a straight knee is singular for the height hold).

    """
    if com_height is None:
        com_height = model.com_height
    if not math.isfinite(com_height) or not math.isfinite(pitch):
        raise ValueError(f'standing_pose: com_height {com_height!r} and pitch {pitch!r} '
                         'must be finite')
    big_l1, big_l2 = effective_lengths(model)
    height = com_height - model.foot_radius
    if not abs(big_l1 - big_l2) < height < big_l1 + big_l2:
        raise ValueError(
            f'standing_pose: com_height {com_height!r} out of reach: the CoM height above '
            f'the foot centre must lie in ({abs(big_l1 - big_l2):.4f}, '
            f'{big_l1 + big_l2:.4f}) m')
    cos_knee = (height * height - big_l1 * big_l1 - big_l2 * big_l2) / (2.0 * big_l1 * big_l2)
    q_knee = math.acos(max(-1.0, min(1.0, cos_knee)))
    phi1 = -math.atan2(big_l2 * math.sin(q_knee), big_l1 + big_l2 * math.cos(q_knee))
    return phi1 - pitch, q_knee
