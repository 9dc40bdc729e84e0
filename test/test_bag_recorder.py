"""
A short real run of sim_bridge recorded by BagRecorder, read back by TWO readers.

The bridge runs in this process (realtime mode) with a publisher of effort
commands and an impulse; the recorder (raw CDR subscriptions) writes the bag.
The bag is then read with ``mcap_ros2`` (mcap's reader + ROS 2 decoder) and
with ``rosbags`` (``AnyReader``), which share no code: both must give the
same messages, and those must agree with what an ordinary rclpy subscription
received during the run.
"""

import math
from pathlib import Path
import time

from hip_reflex.eval.bag import BagWriter, read_topics
from hip_reflex.eval.bag_recorder import BagRecorder, message_class, type_name_of
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')

TOPICS = (('/joint_states', 'sensor_msgs/msg/JointState'),
          ('/imu/data', 'sensor_msgs/msg/Imu'),
          ('/clock', 'rosgraph_msgs/msg/Clock'),
          ('/sim_bridge/ground_truth', 'nav_msgs/msg/Odometry'),
          ('/effort_controller/commands', 'std_msgs/msg/Float64MultiArray'),
          ('/sim_bridge/impulse', 'geometry_msgs/msg/TwistStamped'),
          ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'))


def test_type_names_and_classes():
    from sensor_msgs.msg import JointState
    assert type_name_of(JointState) == 'sensor_msgs/msg/JointState'
    assert message_class('sensor_msgs/msg/JointState') is JointState
    with pytest.raises(ValueError, match='not importable'):
        message_class('sensor_msgs/msg/NoSuchThing')


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from sim_bridge.node import SimBridgeNode
    from std_msgs.msg import Float64MultiArray
    path = tmp_path_factory.mktemp('bag') / 'run.mcap'
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    bridge = SimBridgeNode(context=context,
                           parameter_overrides=[Parameter('mode', value='realtime')])
    node = rclpy.create_node('bag_test', context=context)
    received = []
    node.create_subscription(JointState, '/joint_states',
                             lambda m: received.append(tuple(m.position)),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    commands = node.create_publisher(Float64MultiArray, '/effort_controller/commands', 10)
    impulse = node.create_publisher(TwistStamped, '/sim_bridge/impulse', 10)
    for n in (bridge, node):
        executor.add_node(n)
    recorder = None
    try:
        deadline = time.monotonic() + 10.0
        while not bridge.count_subscribers('/sim_bridge/impulse') or \
                not node.count_publishers('/joint_states'):
            assert time.monotonic() < deadline, 'the bridge did not come up'
            executor.spin_once(timeout_sec=0.01)
        recorder = BagRecorder(node, BagWriter(path), TOPICS)
        started = time.monotonic()
        sent_impulse = False
        received.clear()
        # Bounded in count and in wall time (the machine may be loaded).
        while recorder.counts['/joint_states'] < 300 and time.monotonic() - started < 20.0:
            executor.spin_once(timeout_sec=0.005)
            commands.publish(Float64MultiArray(data=list(bridge.observation.joints.effort)))
            if not sent_impulse and recorder.counts['/joint_states'] > 100:
                msg = TwistStamped()
                msg.twist.linear.x = 0.05
                impulse.publish(msg)
                sent_impulse = True
        summary = recorder.close()
        recorder = None
        heard = list(received)
    finally:
        if recorder is not None:
            recorder.close()
        for n in (bridge, node):
            executor.remove_node(n)
            n.destroy_node()
        rclpy.shutdown(context=context)
    return path, summary, heard


def test_both_readers_agree_with_each_other_and_with_the_live_subscription(recorded):
    from rosbags.highlevel import AnyReader
    path, summary, heard = recorded
    by_mcap = {}
    for topic, log_ns, msg in read_topics(path):
        by_mcap.setdefault(topic, []).append((log_ns, msg))
    by_rosbags = {}
    with AnyReader([Path(path)]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == dict(TOPICS)
        for connection, log_ns, raw in reader.messages():
            by_rosbags.setdefault(connection.topic, []).append(
                (log_ns, reader.deserialize(raw, connection.msgtype)))
    counts = {topic: len(v) for topic, v in by_mcap.items()}
    assert counts == {topic: len(v) for topic, v in by_rosbags.items()}
    assert counts == {k: v for k, v in summary.counts.items() if v}
    assert counts['/joint_states'] >= 300 and counts['/sim_bridge/ground_truth'] > 200
    assert counts['/sim_bridge/impulse'] == 1 and counts['/effort_controller/commands'] > 50
    joints_mcap = [tuple(m.position) for _, m in by_mcap['/joint_states']]
    joints_rosbags = [tuple(m.position.tolist()) for _, m in by_rosbags['/joint_states']]
    assert joints_mcap == joints_rosbags
    assert by_mcap['/joint_states'][0][1].name == ['left_hip', 'left_knee', 'right_hip',
                                                   'right_knee']
    # What the recorder stored is what a normal subscription decoded: the same
    # samples (one may have caught a few more at either end).
    common = set(joints_mcap) & set(heard)
    assert len(common) >= 0.9 * min(len(joints_mcap), len(heard))
    # Odometry: header stamps increase, and the recorded impulse is the one sent.
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
              for _, m in by_rosbags['/sim_bridge/ground_truth']]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert by_mcap['/sim_bridge/impulse'][0][1].twist.linear.x == 0.05
    assert math.isclose(by_rosbags['/sim_bridge/impulse'][0][1].twist.linear.x, 0.05)
    # Log times are the receive times, non-decreasing per topic in file order.
    logs = [t for t, _ in by_mcap['/joint_states']]
    assert all(b >= a for a, b in zip(logs, logs[1:]))
