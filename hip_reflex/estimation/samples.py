"""
The estimator's plain data: the joint and IMU samples it takes and the state it gives.

:class:`JointSample` and :class:`ImuSample` are ``sensor_msgs/JointState`` and
``sensor_msgs/Imu`` without ROS (the nodes convert the messages);
:class:`EstimatedState` is the fused LIPFM state with the leg angles the
height hold needs.
"""

from dataclasses import dataclass
from typing import Optional, Sequence


@dataclass(frozen=True)
class JointSample:
    """
    One ``sensor_msgs/JointState`` as plain data.

    Attributes
    ----------
    stamp : float
        Header stamp [s].
    names : sequence of str
        Joint names; any order, extra joints allowed.
    position : sequence of float
        Joint angles [rad], one per name.
    velocity : sequence of float
        Joint rates [rad/s], one per name (required).
    effort : sequence of float
        Efforts [N m]; empty or one per name (not used).

    """

    stamp: float
    names: Sequence[str]
    position: Sequence[float]
    velocity: Sequence[float]
    effort: Sequence[float] = ()


@dataclass(frozen=True)
class ImuSample:
    """
    One ``sensor_msgs/Imu`` as plain data, in the IMU's frame.

    Attributes
    ----------
    stamp : float
        Header stamp [s].
    orientation_xyzw : sequence of 4 float
        IMU-to-world quaternion (x, y, z, w); any heading.
    angular_velocity : sequence of 3 float
        Angular velocity in the IMU frame [rad/s].
    linear_acceleration : sequence of 3 float
        Specific force in the IMU frame [m/s^2] (checked, not used).
    frame_id : str or None
        The message's ``header.frame_id`` (None: not given, not checked).

    """

    stamp: float
    orientation_xyzw: Sequence[float]
    angular_velocity: Sequence[float]
    linear_acceleration: Sequence[float] = (0.0, 0.0, 0.0)
    frame_id: Optional[str] = None


@dataclass(frozen=True)
class EstimatedState:
    """
    The estimated LIPFM state and what the height hold needs.

    Attributes
    ----------
    stamp : float
        Latest of the two input stamps [s].
    x, x_dot : float
        Whole-robot CoM x minus foot-centre x [m] and its rate [m/s].
    theta, theta_dot : float
        Trunk pitch [rad] and rate [rad/s].
    z, z_dot : float
        Whole-robot CoM height above the ground [m] and its rate [m/s].
    q_hip, q_knee : float
        Hip and knee angles averaged over the legs [rad].
    joint_stamp, imu_stamp : float
        Stamps of the joint and IMU samples used [s].

    """

    stamp: float
    x: float
    x_dot: float
    theta: float
    theta_dot: float
    z: float
    z_dot: float
    q_hip: float = 0.0
    q_knee: float = 0.0
    joint_stamp: float = 0.0
    imu_stamp: float = 0.0

    @property
    def oldest_stamp(self) -> float:
        """Stamp of the older of the two input streams [s] (for staleness)."""
        return self.joint_stamp if self.joint_stamp < self.imu_stamp else self.imu_stamp

    def lipfm_state(self):
        """Return ``hip_reflex.model.lipfm.LipfmState(x, x_dot, theta, theta_dot)``."""
        from hip_reflex.model.lipfm import LipfmState
        return LipfmState(self.x, self.x_dot, self.theta, self.theta_dot)
