"""
The floor of a 1 kHz rclpy controller: a bare echo node (baseline of bench_latency.py).

Subscribes ``/joint_states`` and ``/imu/data`` with sensor-data QoS (as the
reflex does), pairs them by stamp and publishes one Float64MultiArray
``[hip velocity, gyro y]`` per pair on ``--topic`` (reliable).  Nothing else:
what a Python ROS 2 node costs before it computes anything.  ``--executor``
picks rclpy's ``SingleThreadedExecutor`` or ``EventsExecutor``; both are spun
with ``spin_once`` (the EventsExecutor's ``spin()`` ran no timers in rclpy
7.1.6 here), until SIGINT or SIGTERM.  ``--sink`` runs the other end instead:
a node with one reliable subscription to ``--topic`` that does nothing, so
that the echo publishes to a subscriber in another process, as the reflex
does to the simulator (a reliable subscriber costs the publisher ~5 % of a
core at 1 kHz here).

Usage::

    python benchmarks/bare_echo.py --executor events [--topic /echo/commands] [--sink]
"""

import argparse
import signal
import sys


def main(argv=None) -> int:
    """Run the echo until SIGINT/SIGTERM."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--executor', choices=('events', 'single_threaded'), default='events')
    parser.add_argument('--topic', default='/echo/commands')
    parser.add_argument('--sink', action='store_true',
                        help='subscribe --topic (reliable) and do nothing')
    args = parser.parse_args(argv)
    import rclpy
    from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    node = rclpy.create_node('bare_echo_sink' if args.sink else 'bare_echo')
    if args.sink:
        node.create_subscription(Float64MultiArray, args.topic, lambda m: None,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        return _spin(node, args.executor, stop)
    pub = node.create_publisher(Float64MultiArray, args.topic,
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    last = {'joints': (None, 0.0), 'imu': (None, 0.0)}  # stream -> (stamp, value)

    def answer(stream, other, stamp, value):
        # Pair by stamp like the reflex: answer once both messages of a stamp are in.
        last[stream] = (stamp, value)
        if last[other][0] == stamp:
            hip, gyro = (value, last[other][1]) if stream == 'joints' else \
                (last[other][1], value)
            pub.publish(Float64MultiArray(data=[hip, gyro]))

    node.create_subscription(
        JointState, '/joint_states',
        lambda m: answer('joints', 'imu', (m.header.stamp.sec, m.header.stamp.nanosec),
                         m.velocity[0]), qos_profile_sensor_data)
    node.create_subscription(
        Imu, '/imu/data',
        lambda m: answer('imu', 'joints', (m.header.stamp.sec, m.header.stamp.nanosec),
                         m.angular_velocity.y), qos_profile_sensor_data)
    return _spin(node, args.executor, stop)


def _spin(node, executor_name: str, stop) -> int:
    """Spin ``node`` until a signal was recorded in ``stop``, then shut down."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    if executor_name == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
