"""
Sensor messages of a standing robot in a given LIPFM state (for tests and demos).

:func:`sensor_messages` returns the ``sensor_msgs/JointState`` and
``sensor_msgs/Imu`` that the robot of ``docs/conventions.md`` would send with
its whole-robot CoM at ``(x, z)`` over the foot, moving at ``(x_dot, z_dot)``,
and the trunk at pitch ``theta`` turning at ``theta_dot``: the inverse of the
estimator, built from the effective foot-to-CoM chain of
:mod:`hip_reflex.model.leg_kinematics` (closed-form two-link inverse kinematics,
knee bent forward; both legs alike; a foot sphere rolling without slipping).
"""

import math
from typing import Optional, Tuple

from hip_reflex.model.leg_kinematics import effective_lengths
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.nodes.conversions import stamp_to_msg
from hip_reflex.nodes.shared import DEFAULT_IMU_FRAME
from sensor_msgs.msg import Imu, JointState


def leg_state_for(model: RobotModel, x: float, theta: float, x_dot: float = 0.0,
                  theta_dot: float = 0.0, z: Optional[float] = None, z_dot: float = 0.0
                  ) -> Tuple[float, float, float, float]:
    """
    Return ``(q_hip, q_knee, qd_hip, qd_knee)`` for a CoM state.

    Parameters
    ----------
    model : RobotModel
        The robot.
    x : float
        CoM minus foot-centre x [m].
    theta : float
        Trunk pitch [rad].
    x_dot, theta_dot : float
        CoM horizontal rate [m/s], trunk pitch rate [rad/s].
    z : float, optional
        CoM height above the ground [m]; default ``model.com_height``.
    z_dot : float
        Its rate [m/s].

    Raises
    ------
    ValueError
        If the point is out of the legs' reach.

    """
    if z is None:
        z = model.com_height
    big_l1, big_l2 = effective_lengths(model)
    h = z - model.foot_radius  # CoM height above the foot centre [m]
    d2 = x * x + h * h
    cos_knee = (d2 - big_l1 ** 2 - big_l2 ** 2) / (2.0 * big_l1 * big_l2)
    if not -1.0 < cos_knee < 1.0:
        raise ValueError(f'CoM at x={x!r}, z={z!r} is out of reach of the legs')
    q_knee = math.acos(cos_knee)
    phi1 = math.atan2(x, h) - math.atan2(big_l2 * math.sin(q_knee),
                                         big_l1 + big_l2 * math.cos(q_knee))
    phi2 = phi1 + q_knee
    # [x_dot, z_dot] = [[h + r, L2 cos phi2 + r], [-x, -L2 sin phi2]] [rate1, qd_knee]:
    # the CoM Jacobian plus the rolling foot sphere's centre velocity r phi2_dot
    # (x_dot is the world CoM velocity, as the estimator's rolling_foot model has it).
    r = model.foot_radius
    a, b = h + r, big_l2 * math.cos(phi2) + r
    c, d = -x, -big_l2 * math.sin(phi2)
    det = a * d - b * c
    rate1 = (d * x_dot - b * z_dot) / det
    qd_knee = (a * z_dot - c * x_dot) / det
    return phi1 - theta, q_knee, rate1 - theta_dot, qd_knee


def sensor_messages(model: RobotModel, stamp: float, x: float = 0.0, x_dot: float = 0.0,
                    theta: float = 0.0, theta_dot: float = 0.0, z: Optional[float] = None,
                    z_dot: float = 0.0, names: Optional[Tuple[str, ...]] = None
                    ) -> Tuple[JointState, Imu]:
    """
    Return ``(JointState, Imu)`` stamped ``stamp`` [s] for the given state.

    ``names`` defaults to ``model.joint_names`` (role order); any order of the
    same names is allowed (joints are matched by name).
    """
    q_hip, q_knee, qd_hip, qd_knee = leg_state_for(model, x, theta, x_dot, theta_dot, z, z_dot)
    roles = model.joint_names
    by_role = {roles[0]: (q_hip, qd_hip), roles[1]: (q_knee, qd_knee),
               roles[2]: (q_hip, qd_hip), roles[3]: (q_knee, qd_knee)}
    names = tuple(names) if names is not None else roles
    joints = JointState()
    joints.header.stamp = stamp_to_msg(stamp)
    joints.name = list(names)
    joints.position = [by_role[n][0] for n in names]
    joints.velocity = [by_role[n][1] for n in names]
    joints.effort = [0.0] * len(names)
    imu = Imu()
    imu.header.stamp = stamp_to_msg(stamp)
    imu.header.frame_id = DEFAULT_IMU_FRAME  # the default imu.frame_id (and the simulator's)
    imu.orientation.y = math.sin(0.5 * theta)
    imu.orientation.w = math.cos(0.5 * theta)
    imu.angular_velocity.y = theta_dot
    imu.linear_acceleration.x = -model.gravity * math.sin(theta)
    imu.linear_acceleration.z = model.gravity * math.cos(theta)
    return joints, imu
