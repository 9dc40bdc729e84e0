"""
Trunk pitch and pitch rate from an IMU, whatever its heading and mounting.

The IMU reports the orientation of *its* frame in a world frame whose
heading (yaw) is arbitrary and drifts, and its angular velocity in its own
frame.  The reflex needs the trunk's pitch ``theta`` and its rate.  With the
trunk-to-world rotation ``R = Rz(yaw) Ry(theta) Rx(roll)``, its third row
is independent of the yaw:

``R[2, 0] = -sin(theta)``, ``R[2, 1] = cos(theta) sin(roll)``,
``R[2, 2] = cos(theta) cos(roll)``.

For a trunk that does not roll past 90 degrees (``cos(roll) > 0``, which a
biped standing or falling forward or backward never does) the sign of
``R[2, 2]`` is that of ``cos(theta)``, so

``theta = atan2(-R[2, 0], sign(R[2, 2]) sqrt(R[2, 1]^2 + R[2, 2]^2))``

exactly, for any yaw and roll and over the whole circle, and the Euler rate
is ``theta_dot = omega_y cos(roll) - omega_z sin(roll)`` with ``omega`` in
the trunk frame and ``cos(roll) = R[2, 2] / cos(theta)``, ``sin(roll) =
R[2, 1] / cos(theta)``.  (At ``theta = +-90`` degrees the roll is undefined
and ``omega_y`` is the rate.)  A formula with the yaw in it, such as
``atan2(-R[2, 0], R[0, 0])`` (that is ``atan2(sin theta, cos(yaw) cos
theta)``), reads ``+-90`` degrees at a heading of 90 degrees: it is not used.

The IMU's mounting is the orientation ``q_m`` of the IMU frame in the trunk
frame (parameter ``imu.mounting_rpy``: roll, pitch, yaw [rad]); the trunk's
orientation is ``q_imu * conj(q_m)`` and the rate in the trunk frame
``R(q_m) omega_imu``.  Quaternions are ``(x, y, z, w)`` (ROS order) and need
not be exactly unit: the rotation's entries are used scaled by ``|q|^2``,
which every ratio and atan2 here ignores.
"""

import math
from typing import Optional, Sequence, Tuple

__all__ = ['mounting_quaternion', 'trunk_pitch_and_rate']

Quaternion = Tuple[float, float, float, float]


def mounting_quaternion(roll: float, pitch: float, yaw: float) -> Optional[Quaternion]:
    """
    Return the ``(x, y, z, w)`` quaternion of ZYX angles [rad], or None for no rotation.

    ``q = q_z(yaw) q_y(pitch) q_x(roll)``: the IMU frame in the trunk frame.
    """
    if roll == 0.0 and pitch == 0.0 and yaw == 0.0:
        return None
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def _times_conjugate(q: Sequence[float], m: Quaternion) -> Quaternion:
    """Return ``q * conj(m)`` (Hamilton product, ``(x, y, z, w)`` order)."""
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = -m[0], -m[1], -m[2], m[3]
    return (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)


def _rotate(m: Quaternion, v: Sequence[float]) -> Tuple[float, float, float]:
    """Return ``R(m) v`` for a unit quaternion ``m``."""
    x, y, z, w = m
    vx, vy, vz = v
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def trunk_pitch_and_rate(q_imu: Sequence[float], omega_imu: Sequence[float],
                         mounting: Optional[Quaternion] = None) -> Tuple[float, float]:
    """
    Return the trunk pitch ``theta`` [rad] and its rate ``theta_dot`` [rad/s].

    Parameters
    ----------
    q_imu : sequence of 4 float
        Orientation ``(x, y, z, w)`` of the IMU frame in the world frame (any yaw).
    omega_imu : sequence of 3 float
        Angular velocity in the IMU frame [rad/s].
    mounting : tuple of 4 float, optional
        Unit quaternion of the IMU frame in the trunk frame
        (:func:`mounting_quaternion`); None: the IMU frame is the trunk frame.

    """
    if mounting is None:
        qx, qy, qz, qw = q_imu
        wx, wy, wz = omega_imu
    else:
        qx, qy, qz, qw = _times_conjugate(q_imu, mounting)
        wx, wy, wz = _rotate(mounting, omega_imu)
    # The third row of R, times |q|^2.
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = qw * qw - qx * qx - qy * qy + qz * qz
    cos_theta = math.copysign(math.sqrt(r21 * r21 + r22 * r22), r22)  # times |q|^2
    theta = math.atan2(-r20, cos_theta)
    if cos_theta == 0.0:  # +-90 degrees: the roll is undefined, omega_y is the rate
        return theta, wy
    return theta, (wy * r22 - wz * r21) / cos_theta
