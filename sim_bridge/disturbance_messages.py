"""
Disturbance messages read by the bridge: ``/push`` wrenches and impulse twists.

Their vectors are read as world-frame arrays; a non-finite component or an
unsupported frame is rejected with a message that names it.
"""

import math

from geometry_msgs.msg import Twist, Wrench
import numpy as np
from sim_bridge.message_values import MessageConversionError


def vector3_values(vector, name: str) -> np.ndarray:
    """
    Return a ``geometry_msgs/Vector3`` as an array, rejecting non-finite values.

    Raises
    ------
    MessageConversionError
        If a component is NaN or infinite; the message names it.

    """
    values = np.array([vector.x, vector.y, vector.z], dtype=float)
    for axis, value in zip('xyz', values):
        if not math.isfinite(value):
            raise MessageConversionError(f'{name}.{axis} = {float(value)} is not finite')
    return values


def push_wrench(wrench: Wrench, frame_id: str, world_frame_id: str) -> tuple:
    """
    Return the force [N] and torque [N m] of a ``/push`` wrench, both in world.

    Raises
    ------
    MessageConversionError
        If ``frame_id`` is neither empty nor ``world_frame_id``, or a component
        is not finite.

    """
    if frame_id not in ('', world_frame_id):
        raise MessageConversionError(
            f'push frame_id {frame_id!r} is not supported; use '
            f'{world_frame_id!r} (world-frame force and torque)')
    return vector3_values(wrench.force, 'force'), vector3_values(wrench.torque, 'torque')


def impulse_twist(twist: Twist) -> tuple:
    """
    Return ``(delta_x_dot, delta_theta_dot, ignored)`` of an impulse twist.

    ``linear.x`` [m/s] and ``angular.y`` [rad/s] act on the planar robot;
    ``ignored`` maps the other four components' names to their values.

    Raises
    ------
    MessageConversionError
        If a component is not finite.

    """
    delta = vector3_values(twist.linear, 'linear')
    delta_omega = vector3_values(twist.angular, 'angular')
    ignored = {'linear.y': delta[1], 'linear.z': delta[2],
               'angular.x': delta_omega[0], 'angular.z': delta_omega[2]}
    return delta[0], delta_omega[1], ignored
