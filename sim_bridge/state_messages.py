"""
The bridge's state topics as serialized messages: joint states, IMU, ground truth, foot.

Each function converts one reading of the plant (:mod:`sim_bridge.observation`,
read only through its attributes) into the CDR bytes of its message
(:mod:`sim_bridge.cdr`: what rclpy reads as that message; the bridge
publishes them as they are), after checking it. Frames follow ``docs/conventions.md``: world is
REP-103 (x forward, z up), trunk pitch ``theta`` is a rotation about +y, the
IMU sits at the trunk CoM aligned with the trunk.
"""

from dataclasses import dataclass
import functools
import math
from typing import Optional, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
from sim_bridge.cdr import StampedLayout
from sim_bridge.message_values import (finite_float, finite_floats, float_list,
                                       MessageConversionError)

#: The 36 zeros of an exact state's covariance (nav_msgs/Odometry).
_NO_COVARIANCE = (0.0,) * 36


@functools.lru_cache(maxsize=16)
def _layout(strings, names=None, doubles=0, sequences=()):
    """Return the :class:`StampedLayout` of one message shape (frame ids, names fixed)."""
    return StampedLayout(strings, names, doubles, sequences)


def joint_state_bytes(joints, stamp: Time, names: Optional[Sequence[str]] = None) -> bytes:
    """
    Serialize a ``JointReading`` as ``sensor_msgs/JointState``.

    Parameters
    ----------
    joints : JointReading
        ``position`` [rad], ``velocity`` [rad/s], ``effort`` [N m] (the
        measured spring torque of the SEA), one entry per joint.
    stamp : builtin_interfaces.msg.Time
        Simulation time of the reading.
    names : sequence of str, optional
        Joint names to publish (default: ``joints.names``); must have one
        entry per joint.

    Returns
    -------
    bytes
        The message, serialized (``header.frame_id`` empty).

    Raises
    ------
    MessageConversionError
        If the arrays and names disagree in length.

    """
    names = tuple(joints.names if names is None else names)
    position = float_list(joints.position, 'position')
    velocity = float_list(joints.velocity, 'velocity')
    effort = float_list(joints.effort, 'effort')
    n = len(names)
    for label, values in (('position', position), ('velocity', velocity), ('effort', effort)):
        if len(values) != n:
            raise MessageConversionError(
                f'joint {label} has {len(values)} values for {n} names {list(names)!r}')
    return _layout(('',), names, 0, (n, n, n)).serialize(
        stamp.sec, stamp.nanosec, (n, *position, n, *velocity, n, *effort))


def covariance_diagonal(variance: float) -> list:
    """
    Return a row-major 3x3 covariance for ``sensor_msgs/Imu``.

    ``variance`` >= 0 gives ``diag(variance, variance, variance)``; a negative
    value means "no estimate of this quantity" and gives ``-1`` in element 0,
    as the message definition asks.
    """
    if not math.isfinite(variance):
        raise MessageConversionError(f'variance must be finite, got {variance!r}')
    if variance < 0.0:
        return [-1.0] + [0.0] * 8
    return [float(variance), 0.0, 0.0, 0.0, float(variance), 0.0, 0.0, 0.0, float(variance)]


@dataclass(frozen=True)
class ImuVariances:
    """
    Diagonal variances reported in ``sensor_msgs/Imu`` (negative = unknown).

    Attributes
    ----------
    orientation : float
        [rad^2] per axis.
    angular_velocity : float
        [(rad/s)^2] per axis.
    linear_acceleration : float
        [(m/s^2)^2] per axis.

    """

    orientation: float = 0.0
    angular_velocity: float = 0.0
    linear_acceleration: float = 0.0


def imu_bytes(imu, stamp: Time, frame_id: str,
              variances: ImuVariances = ImuVariances()) -> bytes:
    """
    Serialize an ``ImuReading`` as ``sensor_msgs/Imu``.

    Parameters
    ----------
    imu : ImuReading
        ``orientation_xyzw`` (trunk to world), ``angular_velocity_body``
        [rad/s] and ``linear_acceleration_body`` [m/s^2] (specific force, +g
        up at rest), both in the trunk (IMU) frame.
    stamp : builtin_interfaces.msg.Time
        Simulation time of the reading.
    frame_id : str
        The IMU frame (``imu_link`` by default in the bridge).
    variances : ImuVariances
        Diagonal covariances to report.

    Returns
    -------
    bytes
        The message, serialized.

    Raises
    ------
    MessageConversionError
        If a vector has the wrong length or a non-finite value, or the
        quaternion is not of unit length.

    """
    quat = finite_floats(imu.orientation_xyzw, 4, 'orientation_xyzw')
    norm = math.sqrt(sum(v * v for v in quat))
    if abs(norm - 1.0) > 1e-6:
        raise MessageConversionError(
            f'orientation_xyzw {quat!r} is not a unit quaternion (norm {norm})')
    omega = finite_floats(imu.angular_velocity_body, 3, 'angular_velocity_body')
    accel = finite_floats(imu.linear_acceleration_body, 3, 'linear_acceleration_body')
    return _layout((frame_id,), None, 37).serialize(
        stamp.sec, stamp.nanosec,
        (*quat, *_covariances(variances.orientation), *omega,
         *_covariances(variances.angular_velocity), *accel,
         *_covariances(variances.linear_acceleration)))


@functools.lru_cache(maxsize=16)
def _covariances(variance: float) -> tuple:
    """:func:`covariance_diagonal` as a tuple, once per variance."""
    return tuple(covariance_diagonal(variance))


def pitch_quaternion(theta: float) -> Quaternion:
    """
    Return the quaternion of a rotation by ``theta`` [rad] about +y.

    ``q = (x, y, z, w) = (0, sin(theta/2), 0, cos(theta/2))``.
    """
    return Quaternion(x=0.0, y=math.sin(0.5 * theta), z=0.0, w=math.cos(0.5 * theta))


def ground_truth_bytes(truth, stamp: Time, frame_id: str = 'world',
                       child_frame_id: str = 'com') -> bytes:
    """
    Serialize a ``GroundTruth`` as ``nav_msgs/Odometry``.

    ``pose.position`` is the whole-robot CoM in the world frame [m],
    ``pose.orientation`` the trunk pitch as a rotation about +y (see
    :func:`pitch_quaternion`), ``twist.linear`` the CoM velocity [m/s] and
    ``twist.angular.y`` the pitch rate [rad/s]. Note: nav_msgs/Odometry
    documents the twist in the child frame; here it is expressed in the
    *world* frame (``frame_id``), because the evaluation reads the horizontal
    CoM velocity x_dot directly. For the pitch rate both frames agree (planar
    motion about y). The covariances are zero: this is the simulator's exact
    state.

    Raises
    ------
    MessageConversionError
        If a vector has the wrong length or a value is not finite.

    """
    position = finite_floats(truth.com_position_world, 3, 'com_position_world')
    velocity = finite_floats(truth.com_velocity_world, 3, 'com_velocity_world')
    theta = finite_float(truth.trunk_pitch, 'trunk_pitch')
    theta_dot = finite_float(truth.trunk_pitch_rate, 'trunk_pitch_rate')
    return _layout((frame_id, child_frame_id), None, 85).serialize(
        stamp.sec, stamp.nanosec,
        (*position, 0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta), *_NO_COVARIANCE,
         *velocity, 0.0, theta_dot, 0.0, *_NO_COVARIANCE))


def foot_bytes(truth, stamp: Time, frame_id: str) -> bytes:
    """
    Serialize a ``GroundTruth``'s foot position as ``geometry_msgs/PointStamped``.

    The point is the mean of both foot-sphere centres in ``frame_id`` (world)
    [m].
    """
    return _layout((frame_id,), None, 3).serialize(
        stamp.sec, stamp.nanosec, [float(v) for v in truth.foot_position_world])
