"""
The QoS profiles of the ``sim_bridge`` node's topics.

The state topics are published RELIABLE, KEEP_LAST 10, VOLATILE, like
ros2_control's joint_state_broadcaster and imu_sensor_broadcaster
(SystemDefaultsQoS). A reliable publisher matches both reliable subscribers
and BEST_EFFORT ones such as ``qos_profile_sensor_data`` (the reflex), whereas a
best-effort publisher would not match a reliable subscriber. ``/clock`` uses
KEEP_LAST 1 BEST_EFFORT, which is what rclpy's TimeSource subscribes with
(rclcpp's ClockQoS). The command subscription is RELIABLE KEEP_LAST 1: only
the newest command matters, a queued stale one must not be applied late.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Sensor topics: reliable (matches reliable and best-effort subscribers).
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: /clock: as rclpy's TimeSource subscribes (rclcpp ClockQoS).
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT)
#: Effort commands: reliable, newest only.
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE)
#: robot_description: reliable, transient local, depth 1 (as robot_state_publisher
#: offers it): a subscriber that comes later still gets the URDF.
DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Disturbances and diagnostics: reliable, every message counts.
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)
