"""
A short real run of sim_bridge recorded by BagRecorder, read back by rosbags and checked live.

The bridge runs in this process (realtime mode) with a publisher of effort
commands and an impulse; the recorder (raw CDR subscriptions) writes the bag
directory.  It is read back with ``rosbags`` (``AnyReader``, directly and
through :func:`hip_reflex.eval.bag.read_topics`), whose CDR decoder shares no
code with rclpy's: the messages must agree with what an ordinary rclpy
subscription received during the run, and ``metadata.yaml`` with the file.
"""

from pathlib import Path
import time

from hip_reflex.eval.bag import read_topics
from hip_reflex.eval.bag_recorder import BagRecorder, message_class, type_name_of
import pytest
import yaml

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
    with pytest.raises(ValueError, match="not a ROS message type name: 'JointState'"):
        message_class('JointState')


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from sim_bridge.node import SimBridgeNode
    from std_msgs.msg import Float64MultiArray
    path = tmp_path_factory.mktemp('bag') / 'run'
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
        recorder = BagRecorder(node, path, TOPICS)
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
        with pytest.raises(ValueError, match='is closed'):
            recorder.add('/late', 'std_msgs/msg/String')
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
    by_reader = {}
    for topic, log_ns, msg in read_topics(path):
        by_reader.setdefault(topic, []).append((log_ns, msg))
    by_rosbags = {}
    with AnyReader([Path(path)]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == dict(TOPICS)
        offered = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        # What the publishers offered (sim_bridge.qos): /clock best effort, the state reliable.
        assert [q.reliability.name for q in offered['/clock']] == ['BEST_EFFORT']
        assert [q.reliability.name for q in offered['/joint_states']] == ['RELIABLE']
        for connection, log_ns, raw in reader.messages():
            by_rosbags.setdefault(connection.topic, []).append(
                (log_ns, reader.deserialize(raw, connection.msgtype)))
    counts = {topic: len(v) for topic, v in by_reader.items()}
    assert counts == {topic: len(v) for topic, v in by_rosbags.items()}
    assert counts == {k: v for k, v in summary.items() if v}
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count']} == summary
    assert info['storage_identifier'] == 'mcap' and info['version'] == 9
    assert counts['/joint_states'] >= 300 and counts['/sim_bridge/ground_truth'] > 200
    assert counts['/sim_bridge/impulse'] == 1 and counts['/effort_controller/commands'] > 50
    joints = [tuple(m.position.tolist()) for _, m in by_reader['/joint_states']]
    joints_rosbags = [tuple(m.position.tolist()) for _, m in by_rosbags['/joint_states']]
    assert joints == joints_rosbags
    assert by_reader['/joint_states'][0][1].name == ['left_hip', 'left_knee', 'right_hip',
                                                     'right_knee']
    # What the recorder stored is what a normal subscription decoded: the same
    # samples (one may have caught a few more at either end).
    common = set(joints) & set(heard)
    assert len(common) >= 0.9 * min(len(joints), len(heard))
    # Odometry: header stamps increase, and the recorded impulse is the one sent.
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
              for _, m in by_rosbags['/sim_bridge/ground_truth']]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert by_reader['/sim_bridge/impulse'][0][1].twist.linear.x == 0.05
    # Log times are the receive times, non-decreasing per topic in file order.
    logs = [t for t, _ in by_reader['/joint_states']]
    assert all(b >= a for a, b in zip(logs, logs[1:]))
