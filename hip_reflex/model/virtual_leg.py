"""
Knee height hold and joint-effort assembly (paper Eqs. 1-2; docs/estimation.md).

Given the total hip torque on the trunk ``tau`` [N m] (from the primitive or
the LQR) and the measured state, return the four joint efforts in
``model.joint_names`` order (left hip, left knee, right hip, right knee).

The virtual leg (paper Eq. 1 with the ankle torque zero, i.e. Eq. 2) runs from
the foot to the whole-robot CoM at ``(x, z)`` (relative to the foot; z above
the ground, which is where the contact point is).  Its force on the robot is
the ground reaction ``F = (F_x, F_z)``; zero moment at the foot gives::

    F_x = (x F_z - tau) / z                                     (Eq. 2)
    F_z = M (g + k_p (z0 - z) - k_d z_dot)       (height hold, clipped >= 0)

Efforts for the URDF rooted at the trunk (a joint effort acts on the child
link, minus on the parent):

* hip: the trunk's CoM is at the hip joints, so the only torque the legs put
  on the trunk is minus the hip efforts: ``u_hip_total = -tau``.
* knee: the shank (with its foot sphere) is the chain between the contact
  point and the knee; its moment balance about the knee (Jacobian transpose of
  the contact point relative to the knee, ``u = J^T F``; the contact point is
  ``r`` = foot radius below the foot centre), with the shank's own weight at
  mid-shank, is::

      u_knee_total = (l2 cos(phi2) + r) F_x - l2 sin(phi2) F_z
                     + n m2 g (l2 / 2) sin(phi2),     phi2 = theta + q_hip + q_knee

  For massless legs this equals the knee row of the trunk-rooted chain's
  ``J^T`` (``-(l1 cos(phi1) F_x - l1 sin(phi1) F_z + tau)``, the paper's
  Eq. 1 knee row with the sign flipped) whenever Eq. 2 holds; with leg masses
  the shank form is the one that still delivers the demanded ground force
  ``F_z`` and therefore the CoM height.  At rest at z0 over the foot it equals
  the exact static gravity torque of the whole robot.

Each hip and each knee gets half (``1/leg_count``) of its total; each effort is
clipped to its joint limit.  See ``docs/estimation.md``.
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from hip_reflex.model.robot_model import RobotModel


@dataclass(frozen=True)
class HeightGains:
    """
    PD gains of the CoM height hold, as accelerations per unit error.

    Attributes
    ----------
    stiffness : float
        k_p [1/s^2]: ``F_z = M (g + k_p (z0 - z) - k_d z_dot)``.
    damping : float
        k_d [1/s].

    """

    stiffness: float = 400.0  # [1/s^2]
    damping: float = 40.0  # [1/s]

    def __post_init__(self):
        for name in ('stiffness', 'damping'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'HeightGains.{name} must be finite and >= 0, got {value!r}')


DEFAULT_HEIGHT_GAINS = HeightGains()


def _check_finite(names: str, *values: float) -> None:
    """Raise ValueError naming the first non-finite of ``values`` (``names``: comma-separated)."""
    # The sum is finite exactly when every value is (bar overflow near 1e308, which the
    # loop then clears): one isfinite on the control path, the loop only to name the culprit.
    if math.isfinite(sum(values)):
        return
    for name, value in zip(names.split(','), values):
        if not math.isfinite(value):
            raise ValueError(f'virtual_leg: {name} must be finite, got {value!r}')


def _clip(value: float, limit: float) -> float:
    return -limit if value < -limit else (limit if value > limit else value)


def ground_force(model: RobotModel, tau: float, x: float, z: float, z_dot: float,
                 z_ref: Optional[float] = None,
                 gains: HeightGains = DEFAULT_HEIGHT_GAINS) -> Tuple[float, float]:
    """
    Return the virtual-leg force (F_x, F_z) [N] on the robot (paper Eq. 2).

    Parameters
    ----------
    model : RobotModel
        The robot.
    tau : float
        Total hip torque on the trunk [N m], positive about +y.
    x : float
        Whole-robot CoM x minus foot-centre x [m].
    z : float
        Whole-robot CoM height above the ground [m], > 0.
    z_dot : float
        Its rate [m/s].
    z_ref : float, optional
        Height target [m]; default ``model.com_height``.
    gains : HeightGains
        Height-hold gains.

    Raises
    ------
    ValueError
        On a non-finite input or ``z <= 0``.

    """
    if z_ref is None:
        z_ref = model.com_height
    _check_finite('tau,x,z,z_dot,z_ref', tau, x, z, z_dot, z_ref)
    if z <= 0.0:
        raise ValueError(f'virtual_leg: CoM height z must be > 0, got {z!r}')
    mass = model.total_mass
    f_z = mass * (model.gravity + gains.stiffness * (z_ref - z) - gains.damping * z_dot)
    if f_z < 0.0:
        f_z = 0.0  # the ground can only push
    return (x * f_z - tau) / z, f_z


def joint_efforts(model: RobotModel, tau: float, theta: float, q_hip: float, q_knee: float,
                  x: float, z: float, z_dot: float, z_ref: Optional[float] = None,
                  gains: HeightGains = DEFAULT_HEIGHT_GAINS
                  ) -> Tuple[float, float, float, float]:
    """
    Return the four joint efforts [N m] in ``model.joint_names`` order.

    Order: (left hip, left knee, right hip, right knee).  Hips:
    ``-tau / leg_count`` each; knees: the shank ``J^T F`` of the module
    docstring divided over the legs; every effort clipped to its joint limit
    (``hip_torque_limit / leg_count`` and ``knee_torque_limit``).

    Parameters
    ----------
    model : RobotModel
        The robot.
    tau : float
        Total hip torque on the trunk [N m] (LIPFM tau, positive about +y).
    theta : float
        Trunk pitch [rad].
    q_hip, q_knee : float
        Hip and knee angles [rad] (average of the legs).
    x : float
        Whole-robot CoM x minus foot-centre x [m].
    z : float
        Whole-robot CoM height above the ground [m], > 0.
    z_dot : float
        Its rate [m/s].
    z_ref : float, optional
        Height target [m]; default ``model.com_height``.
    gains : HeightGains
        Height-hold gains; ``HeightGains(0.0, 0.0)`` gives the pure gravity
        feed-forward ``F_z = M g``.

    Returns
    -------
    tuple of 4 float
        Always finite and within the limits.

    Raises
    ------
    ValueError
        On a non-finite input or ``z <= 0``.

    """
    _check_finite('theta,q_hip,q_knee', theta, q_hip, q_knee)
    f_x, f_z = ground_force(model, tau, x, z, z_dot, z_ref, gains)
    phi2 = theta + q_hip + q_knee
    sin2 = math.sin(phi2)
    l2 = model.shank_length
    knee_total = ((l2 * math.cos(phi2) + model.foot_radius) * f_x - l2 * sin2 * f_z
                  + model.leg_count * model.shank_mass * model.gravity * 0.5 * l2 * sin2)
    share = 1.0 / model.leg_count
    hip = _clip(-tau * share, model.hip_joint_limit)
    knee = _clip(knee_total * share, model.knee_torque_limit)
    return hip, knee, hip, knee


def trunk_torque(model: RobotModel, efforts) -> float:
    """
    Return the LIPFM torque on the trunk from joint efforts: ``-(u_lh + u_rh)``.

    ``efforts`` is in ``model.joint_names`` order.
    """
    return -(efforts[0] + efforts[2])
