"""
Messages to and from the ROS-free dataclasses.

``sensor_msgs/JointState`` -> :class:`hip_reflex.estimation.estimator.JointSample`,
``sensor_msgs/Imu`` -> :class:`hip_reflex.estimation.estimator.ImuSample` (the
estimator validates the content and counts rejections), stamps to and from
``builtin_interfaces/Time``, and the estimate to the labelled ``~/state``
array.  A conversion only copies (or wraps); it raises ``ValueError``/``TypeError`` on a
message it cannot read at all (the callbacks count and drop those).
"""

import math
from typing import Optional

from hip_reflex.estimation.estimator import Estimator, EstimatorConfig, ImuSample, JointSample
from hip_reflex.estimation.stamp_reference import STREAM_TOLERANCE
from hip_reflex.nodes.layouts import labelled_array, LabelledArray, STATE_LABELS
from rclpy.duration import Duration
from rclpy.time import Time
from std_msgs.msg import Float64MultiArray


def seconds(sec: int, nanosec: int) -> float:
    """Return a stamp's ``sec`` and ``nanosec`` as seconds [s] (every reader's one rule)."""
    return sec + nanosec * 1e-9


def stamp_to_seconds(stamp) -> float:
    """Return a ``builtin_interfaces/Time`` as seconds [s]."""
    return seconds(stamp.sec, stamp.nanosec)


def stamp_to_msg(seconds: float):
    """Return seconds [s] >= 0 as ``builtin_interfaces/Time`` (nanosecond rounding)."""
    if not math.isfinite(seconds) or seconds < 0.0:
        raise ValueError(f'stamp must be finite and >= 0, got {seconds!r}')
    return Time(nanoseconds=int(round(seconds * 1e9))).to_msg()


def duration_to_msg(seconds: float):
    """Return seconds [s] >= 0 as ``builtin_interfaces/Duration`` (nanosecond rounding)."""
    if not math.isfinite(seconds) or seconds < 0.0:
        raise ValueError(f'duration must be finite and >= 0, got {seconds!r}')
    return Duration(nanoseconds=int(round(seconds * 1e9))).to_msg()


def joint_sample_from_msg(msg) -> JointSample:
    """
    Wrap a ``sensor_msgs/JointState`` as a :class:`JointSample`.

    The sample refers to the message's sequences (no copies in the control
    path): rclpy hands each callback a message of its own, and the estimator
    copies what it keeps.
    """
    return JointSample(stamp=stamp_to_seconds(msg.header.stamp), names=msg.name,
                       position=msg.position, velocity=msg.velocity, effort=msg.effort)


def imu_sample_from_msg(msg) -> ImuSample:
    """Copy a ``sensor_msgs/Imu`` into an :class:`ImuSample`."""
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    header = msg.header
    return ImuSample(stamp=stamp_to_seconds(header.stamp),
                     orientation_xyzw=(q.x, q.y, q.z, q.w),
                     angular_velocity=(w.x, w.y, w.z),
                     linear_acceleration=(a.x, a.y, a.z), frame_id=header.frame_id)


def make_estimator(shared) -> Estimator:
    """
    Return a fresh estimator for a node's shared configuration.

    ``shared`` is a :class:`hip_reflex.nodes.shared.SharedConfig`: the robot
    model, the IMU's frame and mounting.  Its future-stamp tolerance is
    ``STREAM_TOLERANCE``: the nodes check each stream against its own time
    base (``hip_reflex.estimation.stamp_reference``).
    """
    return Estimator(shared.model, EstimatorConfig(
        future_tolerance=STREAM_TOLERANCE, imu_frame_id=shared.imu_frame_id or None,
        imu_mounting=shared.imu_mounting))


def state_to_msg(stamp: float, estimate, stable_offset: float,
                 out: Optional[LabelledArray] = None) -> Float64MultiArray:
    """Return the labelled ``~/state`` array (``STATE_LABELS``); reuse ``out`` if given."""
    values = (stamp, estimate.x, estimate.x_dot, estimate.theta, estimate.theta_dot,
              estimate.z, stable_offset)
    if out is not None:
        return out.fill(values)
    return labelled_array(STATE_LABELS, values)
