"""
Conversions between the plant's observation dataclasses and ROS messages.

Everything here is a pure function of its arguments (message objects or
their serialized bytes are built, nothing is published), so it is testable
without DDS. This module gathers them under one name; each concept lives in
its own module: :mod:`sim_bridge.stamps` (time),
:mod:`sim_bridge.state_messages` (joint states, IMU, ground truth, foot, as
CDR bytes: :mod:`sim_bridge.cdr`), :mod:`sim_bridge.disturbance_messages`
(``/push`` and impulse), :mod:`sim_bridge.diagnostics` (``/diagnostics``)
and :mod:`sim_bridge.message_values` (the value checks and their error).
"""

from sim_bridge.diagnostics import (bridge_statuses, BridgeHealth, diagnostic_array,
                                    diagnostic_status, HealthCounters, SLOW_FRACTION)
from sim_bridge.disturbance_messages import impulse_twist, push_wrench, vector3_values
from sim_bridge.message_values import MessageConversionError
from sim_bridge.stamps import (clock_message, NANOSECONDS_PER_SECOND, seconds_to_nanoseconds,
                               stamp_from_nanoseconds)
from sim_bridge.state_messages import (covariance_diagonal, foot_bytes, ground_truth_bytes,
                                       imu_bytes, ImuVariances, joint_state_bytes,
                                       pitch_quaternion)

__all__ = [
    'bridge_statuses', 'BridgeHealth', 'clock_message', 'covariance_diagonal',
    'diagnostic_array', 'diagnostic_status', 'foot_bytes', 'ground_truth_bytes',
    'HealthCounters', 'impulse_twist', 'imu_bytes', 'ImuVariances', 'joint_state_bytes',
    'MessageConversionError', 'NANOSECONDS_PER_SECOND', 'pitch_quaternion', 'push_wrench',
    'seconds_to_nanoseconds', 'SLOW_FRACTION', 'stamp_from_nanoseconds', 'vector3_values',
]
