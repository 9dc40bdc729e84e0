"""Tests of the observation -> ROS message conversions and the diagnostic levels."""

import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, Vector3
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu, JointState

from sim_bridge import messages
from sim_bridge.command_filter import CommandFilter
from sim_bridge.plant import GroundTruth, ImuReading, JointReading

NAMES = ('left_hip', 'left_knee', 'right_hip', 'right_knee')


def joints():
    """Return a JointReading with distinct values per field and joint."""
    return JointReading(NAMES, np.array([-0.3, 0.6, -0.31, 0.61]),
                        np.array([0.1, -0.2, 0.3, -0.4]), np.array([0.5, 4.9, -0.5, 5.1]))


def truth(theta=0.2, fallen=False):
    """Return a GroundTruth with distinct values."""
    return GroundTruth(np.array([0.01, 0.0, 0.4]), np.array([0.2, 0.0, -0.01]),
                       np.array([0.0, 0.0, 0.02]), theta, -0.5,
                       np.array([1.0, 0.0, 210.0]), fallen)


@settings(max_examples=100, deadline=None)
@given(st.integers(min_value=0, max_value=2**62))
def test_stamp_round_trip(time_ns):
    stamp = messages.stamp_from_nanoseconds(time_ns)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert stamp.sec * 1_000_000_000 + stamp.nanosec == time_ns


@pytest.mark.parametrize('bad', [-1, 1.5])
def test_stamp_rejects(bad):
    with pytest.raises(messages.MessageConversionError, match='time_ns'):
        messages.stamp_from_nanoseconds(bad)


def test_seconds_to_nanoseconds_on_the_millisecond_grid():
    # Accumulated float steps land on whole nanoseconds.
    t = 0.0
    for k in range(1, 5001):
        t += 0.001
        assert messages.seconds_to_nanoseconds(t) == k * 1_000_000
    with pytest.raises(messages.MessageConversionError, match='finite'):
        messages.seconds_to_nanoseconds(math.nan)
    with pytest.raises(messages.MessageConversionError, match='>= 0'):
        messages.seconds_to_nanoseconds(-0.001)


def test_clock():
    stamp = messages.stamp_from_nanoseconds(3_000_000_007)
    assert messages.clock_message(stamp).clock == stamp


def test_joint_state_fields_and_order():
    stamp = messages.stamp_from_nanoseconds(12_000_000)
    reading = joints()
    msg = deserialize_message(messages.joint_state_bytes(reading, stamp), JointState)
    assert msg.header.stamp == stamp
    assert msg.name == list(NAMES)
    np.testing.assert_array_equal(msg.position, reading.position)
    np.testing.assert_array_equal(msg.velocity, reading.velocity)
    np.testing.assert_array_equal(msg.effort, reading.effort)
    renamed = deserialize_message(
        messages.joint_state_bytes(reading, stamp, ['a', 'b', 'c', 'd']), JointState)
    assert renamed.name == ['a', 'b', 'c', 'd']
    with pytest.raises(messages.MessageConversionError, match='4 values for 3 names'):
        messages.joint_state_bytes(reading, stamp, ['a', 'b', 'c'])


def test_covariance_diagonal():
    assert messages.covariance_diagonal(0.5) == [0.5, 0, 0, 0, 0.5, 0, 0, 0, 0.5]
    unknown = messages.covariance_diagonal(-1.0)
    assert unknown[0] == -1.0 and not any(unknown[1:])
    with pytest.raises(messages.MessageConversionError, match='variance'):
        messages.covariance_diagonal(math.inf)


def test_imu_bytes():
    quat = Rotation.from_euler('y', 0.3).as_quat()  # x, y, z, w
    reading = ImuReading(quat, np.array([0.0, 0.7, 0.0]), np.array([0.1, 0.0, 9.8]))
    stamp = messages.stamp_from_nanoseconds(5)
    msg = deserialize_message(messages.imu_bytes(reading, stamp, 'imu_link',
                                                 messages.ImuVariances(1e-6, -1.0, 0.01)), Imu)
    assert msg.header.frame_id == 'imu_link' and msg.header.stamp == stamp
    got = [msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w]
    np.testing.assert_allclose(got, quat)
    assert (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) == (
        0.0, 0.7, 0.0)
    assert (msg.linear_acceleration.x, msg.linear_acceleration.z) == (0.1, 9.8)
    assert list(msg.orientation_covariance) == messages.covariance_diagonal(1e-6)
    assert msg.angular_velocity_covariance[0] == -1.0
    assert msg.linear_acceleration_covariance[4] == 0.01


def test_imu_rejects_bad_readings():
    stamp = messages.stamp_from_nanoseconds(0)
    bad_quat = ImuReading(np.array([0.0, 0.0, 0.0, 2.0]), np.zeros(3), np.zeros(3))
    with pytest.raises(messages.MessageConversionError, match='not a unit quaternion'):
        messages.imu_bytes(bad_quat, stamp, 'imu_link')
    nan = ImuReading(np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, math.nan, 0.0]),
                     np.zeros(3))
    with pytest.raises(messages.MessageConversionError, match='angular_velocity_body'):
        messages.imu_bytes(nan, stamp, 'imu_link')
    short = ImuReading(np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros(2))
    with pytest.raises(messages.MessageConversionError, match='must have 3 values, got 2'):
        messages.imu_bytes(short, stamp, 'imu_link')


@settings(max_examples=50, deadline=None)
@given(st.floats(-3.0, 3.0))
def test_pitch_quaternion_tilts_trunk_up_axis_forward(theta):
    # docs/conventions.md: the trunk z axis in world is (sin theta, 0, cos theta).
    q = messages.pitch_quaternion(theta)
    up = Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(up, [math.sin(theta), 0.0, math.cos(theta)], atol=1e-12)


def test_ground_truth_bytes():
    stamp = messages.stamp_from_nanoseconds(42)
    gt = truth(theta=0.2)
    msg = deserialize_message(messages.ground_truth_bytes(gt, stamp, 'world', 'com'), Odometry)
    assert msg.header.frame_id == 'world' and msg.child_frame_id == 'com'
    p = msg.pose.pose.position
    assert (p.x, p.y, p.z) == (0.01, 0.0, 0.4)
    q = msg.pose.pose.orientation
    assert Rotation.from_quat([q.x, q.y, q.z, q.w]).as_rotvec() == pytest.approx([0, 0.2, 0])
    v = msg.twist.twist.linear
    assert (v.x, v.y, v.z) == (0.2, 0.0, -0.01)
    assert msg.twist.twist.angular.y == -0.5
    assert not any(msg.pose.covariance) and not any(msg.twist.covariance)
    with pytest.raises(messages.MessageConversionError, match='trunk_pitch = nan'):
        messages.ground_truth_bytes(truth(theta=math.nan), stamp)


def test_foot_bytes():
    msg = deserialize_message(messages.foot_bytes(
        truth(), messages.stamp_from_nanoseconds(7), 'world'), PointStamped)
    assert msg.header.frame_id == 'world' and msg.header.stamp.nanosec == 7
    assert (msg.point.x, msg.point.y, msg.point.z) == (0.0, 0.0, 0.02)


# ROS strings are C strings of UTF-8: no NUL inside, no lone surrogates.
TEXT = st.text(alphabet=st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
               max_size=12)
VALUE = st.floats(-1e6, 1e6)
TIME_NS = st.integers(min_value=0, max_value=2 ** 31 * 10 ** 9 - 1)


def _is_rclpys(data, msg):
    """
    Check that ``data`` is ``msg``: rclpy reads it back, rosbags writes the same bytes.

    rclpy's own bytes are no reference byte for byte: its padding bytes are
    whatever its buffer held, and its length is its size estimate (up to 8
    bytes of slack at the end, which rosbags' strict reader refuses).
    """
    assert isinstance(data, bytes) and data[:4] == bytes(serialize_message(msg))[:4]
    assert deserialize_message(data, type(msg)) == msg
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    name = type(msg).__module__.split('.')[0] + '/msg/' + type(msg).__name__
    assert bytes(store.serialize_cdr(store.deserialize_cdr(data, name), name)) == data


@settings(deadline=None)
@given(TIME_NS, st.lists(TEXT, max_size=6), st.data())
def test_joint_state_bytes_are_rclpys(time_ns, names, data):
    # What rclpy's serializer writes for the same message, read back by rclpy.
    n = len(names)
    columns = [np.array(data.draw(st.lists(VALUE, min_size=n, max_size=n))) for _ in range(3)]
    reading = JointReading(tuple(names), *columns)
    stamp = messages.stamp_from_nanoseconds(time_ns)
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(names)
    msg.position, msg.velocity, msg.effort = (c.tolist() for c in columns)
    _is_rclpys(messages.joint_state_bytes(reading, stamp), msg)


@settings(deadline=None)
@given(TIME_NS, TEXT, st.floats(-3.0, 3.0), st.lists(VALUE, min_size=6, max_size=6),
       st.sampled_from([0.0, 1e-6, -1.0, 0.25]))
def test_imu_bytes_are_rclpys(time_ns, frame_id, theta, values, variance):
    quat = Rotation.from_euler('y', theta).as_quat()
    reading = ImuReading(quat, np.array(values[:3]), np.array(values[3:]))
    stamp = messages.stamp_from_nanoseconds(time_ns)
    variances = messages.ImuVariances(variance, -1.0, 0.5 * variance)
    msg = Imu()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    o.x, o.y, o.z, o.w = (float(v) for v in quat)
    w.x, w.y, w.z = values[:3]
    a.x, a.y, a.z = values[3:]
    msg.orientation_covariance = messages.covariance_diagonal(variance)
    msg.angular_velocity_covariance = messages.covariance_diagonal(-1.0)
    msg.linear_acceleration_covariance = messages.covariance_diagonal(0.5 * variance)
    _is_rclpys(messages.imu_bytes(reading, stamp, frame_id, variances), msg)


@settings(deadline=None)
@given(TIME_NS, TEXT, TEXT, st.floats(-3.0, 3.0), st.lists(VALUE, min_size=10, max_size=10))
def test_ground_truth_and_foot_bytes_are_rclpys(time_ns, frame_id, child, theta, values):
    gt = GroundTruth(np.array(values[0:3]), np.array(values[3:6]), np.array(values[6:9]),
                     theta, values[9], np.zeros(3), False)
    stamp = messages.stamp_from_nanoseconds(time_ns)
    odom = Odometry()
    odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, frame_id, child
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    p.x, p.y, p.z = values[0:3]
    q.x, q.y, q.z, q.w = 0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta)
    v = odom.twist.twist.linear
    v.x, v.y, v.z = values[3:6]
    odom.twist.twist.angular.y = values[9]
    _is_rclpys(messages.ground_truth_bytes(gt, stamp, frame_id, child), odom)
    foot = PointStamped()
    foot.header.stamp, foot.header.frame_id = stamp, frame_id
    foot.point.x, foot.point.y, foot.point.z = values[6:9]
    _is_rclpys(messages.foot_bytes(gt, stamp, frame_id), foot)


def test_vector3_values():
    np.testing.assert_array_equal(
        messages.vector3_values(Vector3(x=1.0, y=2.0, z=3.0), 'force'), [1.0, 2.0, 3.0])
    with pytest.raises(messages.MessageConversionError, match=r'force\.y = inf is not finite'):
        messages.vector3_values(Vector3(x=1.0, y=math.inf, z=3.0), 'force')


def health(command_filter, now=1.0, **changes):
    """Return a BridgeHealth with defaults for a standing robot in lockstep."""
    values = {'mode': 'lockstep', 'real_time_factor': 30.0, 'target_real_time_factor': 1.0,
              'sim_time': now, 'command': command_filter.status(now), 'command_timeout': 0.1,
              'rejected_since_last_report': 0, 'fallen': False, 'com_height': 0.4,
              'trunk_pitch': 0.0}
    values.update(changes)
    return messages.BridgeHealth(**values)


def by_name(statuses):
    """Index statuses by name, with their key-values as a dict."""
    return {s.name: (s, {kv.key: kv.value for kv in s.values}) for s in statuses}


def test_diagnostics_levels():
    f = CommandFilter(4, 0.1)
    s = by_name(messages.bridge_statuses(health(f)))
    assert set(s) == {'sim_bridge: simulation', 'sim_bridge: commands', 'sim_bridge: robot'}
    assert s['sim_bridge: commands'][0].level == DiagnosticStatus.WARN
    assert 'no command' in s['sim_bridge: commands'][0].message
    assert s['sim_bridge: robot'][0].level == DiagnosticStatus.OK
    assert s['sim_bridge: simulation'][1]['mode'] == 'lockstep'
    assert s['sim_bridge: simulation'][1]['real_time_factor'] == '30'
    assert s['sim_bridge: simulation'][1]['last_disturbance_rejection'] == 'none'
    rejected = by_name(messages.bridge_statuses(health(
        f, rejected_disturbances=3, last_disturbance_rejection='rejected /push: x')))
    assert rejected['sim_bridge: simulation'][1]['rejected_disturbances'] == '3'

    f.submit([1.0, 2.0, 3.0, 4.0], 1.0)
    s = by_name(messages.bridge_statuses(health(f, now=1.05)))
    commands, values = s['sim_bridge: commands']
    assert commands.level == DiagnosticStatus.OK
    assert values['command_age'] == '0.05' and values['timed_out'] == 'false'

    s = by_name(messages.bridge_statuses(health(f, now=1.2)))
    commands, values = s['sim_bridge: commands']
    assert commands.level == DiagnosticStatus.WARN and 'timed out' in commands.message
    assert values['timed_out'] == 'true' and values['efforts'] == '0 0 0 0'

    with pytest.raises(ValueError):
        f.submit([1.0], 1.2)
    s = by_name(messages.bridge_statuses(health(f, now=1.2, rejected_since_last_report=1)))
    commands, values = s['sim_bridge: commands']
    assert commands.level == DiagnosticStatus.ERROR
    assert 'has 1 values, expected 4' in commands.message
    assert values['rejected_commands'] == '1'

    s = by_name(messages.bridge_statuses(health(f, fallen=True)))
    assert s['sim_bridge: robot'][0].level == DiagnosticStatus.ERROR
    assert s['sim_bridge: robot'][0].message == 'fallen'


def test_diagnostics_warns_when_realtime_is_slow():
    f = CommandFilter(4, 0.1)
    slow = by_name(messages.bridge_statuses(
        health(f, mode='realtime', real_time_factor=0.5)))['sim_bridge: simulation'][0]
    assert slow.level == DiagnosticStatus.WARN and 'slower' in slow.message
    fine = by_name(messages.bridge_statuses(
        health(f, mode='realtime', real_time_factor=0.95)))['sim_bridge: simulation'][0]
    assert fine.level == DiagnosticStatus.OK


@pytest.mark.sim
def test_real_plant_observation_converts_consistently():
    """The IMU quaternion of a real plant agrees with its ground-truth pitch."""
    pytest.importorskip('pybullet')
    from sim_bridge.plant import BipedPlant
    plant = BipedPlant()
    try:
        obs = plant.reset(theta=0.1)
        stamp = messages.stamp_from_nanoseconds(0)
        imu = deserialize_message(messages.imu_bytes(obs.imu, stamp, 'imu_link'), Imu)
        odom = deserialize_message(messages.ground_truth_bytes(obs.truth, stamp), Odometry)
        js = deserialize_message(messages.joint_state_bytes(obs.joints, stamp), JointState)
    finally:
        plant.close()
    q_imu = [imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w]
    q_gt = odom.pose.pose.orientation
    angle = (Rotation.from_quat(q_imu).inv()
             * Rotation.from_quat([q_gt.x, q_gt.y, q_gt.z, q_gt.w])).magnitude()
    assert angle == pytest.approx(0.0, abs=1e-6)
    assert obs.truth.trunk_pitch == pytest.approx(0.1, abs=1e-6)
    assert js.name == list(plant.joint_names)
    # At rest the accelerometer reads +g along the trunk's up axis (conventions.md).
    assert imu.linear_acceleration.z == pytest.approx(9.81 * math.cos(0.1), rel=1e-3)


def test_messages_of_other_shapes_in_turn_keep_their_own_layout():
    # The layouts are cached per frame id and joint names: alternating shapes
    # must each read back as their own message.
    stamp = messages.stamp_from_nanoseconds(2_000_000)
    quat = Rotation.from_euler('y', -0.2).as_quat()
    imu = ImuReading(quat, np.array([0.0, -0.4, 0.0]), np.array([0.5, 0.0, 9.7]))
    three = JointReading(NAMES[:3], np.zeros(3), np.ones(3), -np.ones(3))
    for _ in range(2):
        for frame, names in (('imu_link', NAMES), ('i', ('a', 'bb', 'ccc', 'dddd')),
                             ('a_much_longer_frame', NAMES[:3])):
            got = deserialize_message(messages.imu_bytes(imu, stamp, frame), Imu)
            assert got.header.frame_id == frame and got.angular_velocity.y == -0.4
            reading = three if len(names) == 3 else joints()
            js = deserialize_message(messages.joint_state_bytes(reading, stamp, names),
                                     JointState)
            assert js.name == list(names)
            np.testing.assert_array_equal(js.effort, reading.effort)
            odom = deserialize_message(
                messages.ground_truth_bytes(truth(-0.3), stamp, frame, frame + 'c'), Odometry)
            assert (odom.header.frame_id, odom.child_frame_id) == (frame, frame + 'c')
            assert odom.twist.twist.angular.y == -0.5
