"""
The sensor messages read from their bytes (hip_reflex.nodes.wire) against rclpy.

Every message is serialized by rclpy (the middleware's own CDR writer); the
reader must give exactly the sample that rclpy's deserialization and the
message conversions give, for any content, and refuse what it cannot read.
"""

import math
import struct

from geometry_msgs.msg import PointStamped
from hip_reflex.nodes import conversions, wire
from hypothesis import given, strategies as st
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

# ROS strings are C strings of UTF-8: no NUL inside, no lone surrogates.
TEXT = st.text(alphabet=st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
               max_size=12)
DOUBLES = st.floats(allow_nan=True, allow_infinity=True, width=64)
STAMP = st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 999_999_999))


def _bits(values):
    """Compare float sequences bit for bit (NaN included)."""
    return struct.pack(f'<{len(values)}d', *values)


def _same_joint_sample(a, b):
    assert a.stamp == b.stamp
    assert tuple(a.names) == tuple(b.names)
    for field in ('position', 'velocity', 'effort'):
        assert _bits(tuple(getattr(a, field))) == _bits(tuple(getattr(b, field))), field


def _same_imu_sample(a, b):
    assert a.stamp == b.stamp and a.frame_id == b.frame_id
    for field in ('orientation_xyzw', 'angular_velocity', 'linear_acceleration'):
        assert _bits(tuple(getattr(a, field))) == _bits(tuple(getattr(b, field))), field


def _joint_state(stamp, frame_id, names, position, velocity, effort):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    msg.name, msg.position, msg.velocity, msg.effort = names, position, velocity, effort
    return msg


def _imu(stamp, frame_id, values):
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    q.x, q.y, q.z, q.w, w.x, w.y, w.z, a.x, a.y, a.z = values[:10]
    msg.orientation_covariance = list(values[10:19])
    msg.angular_velocity_covariance = list(values[19:28])
    msg.linear_acceleration_covariance = list(values[28:37])
    return msg


def _rclpy_joint_sample(data):
    return conversions.joint_sample_from_msg(deserialize_message(data, JointState))


def _rclpy_imu_sample(data):
    return conversions.imu_sample_from_msg(deserialize_message(data, Imu))


@given(STAMP, TEXT, st.lists(TEXT, max_size=7), st.lists(DOUBLES, max_size=7),
       st.lists(DOUBLES, max_size=7), st.lists(DOUBLES, max_size=7))
def test_joint_state_reads_as_rclpy_does(stamp, frame_id, names, position, velocity, effort):
    data = bytes(serialize_message(
        _joint_state(stamp, frame_id, names, position, velocity, effort)))
    _same_joint_sample(wire.JointStateReader().read(data), _rclpy_joint_sample(data))


@given(STAMP, TEXT, st.lists(DOUBLES, min_size=37, max_size=37))
def test_imu_reads_as_rclpy_does(stamp, frame_id, values):
    data = bytes(serialize_message(_imu(stamp, frame_id, values)))
    _same_imu_sample(wire.read_imu(data), _rclpy_imu_sample(data))


def _odometry(stamp, frame_id, child_frame_id, values):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z = values[:13]
    msg.pose.covariance = list(values[13:49])
    msg.twist.covariance = list(values[49:85])
    return msg


def _point_stamped(stamp, frame_id, values):
    msg = PointStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    msg.point.x, msg.point.y, msg.point.z = values
    return msg


def _multi_array(dims, offset, values):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                      for label, size, stride in dims]
    msg.layout.data_offset = offset
    msg.data = values
    return msg


@given(STAMP, TEXT, TEXT, st.lists(DOUBLES, min_size=85, max_size=85))
def test_odometry_reads_as_rclpy_does(stamp, frame_id, child_frame_id, values):
    data = bytes(serialize_message(_odometry(stamp, frame_id, child_frame_id, values)))
    got = wire.read_odometry(data)
    msg = deserialize_message(data, Odometry)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    assert got[0] == conversions.stamp_to_seconds(msg.header.stamp)
    assert _bits(sum(got[1:], ())) == _bits((p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z,
                                             w.x, w.y, w.z))


@given(STAMP, TEXT, st.lists(DOUBLES, min_size=3, max_size=3))
def test_point_stamped_reads_as_rclpy_does(stamp, frame_id, values):
    data = bytes(serialize_message(_point_stamped(stamp, frame_id, values)))
    got = wire.read_point_stamped(data)
    msg = deserialize_message(data, PointStamped)
    assert got[0] == conversions.stamp_to_seconds(msg.header.stamp)
    assert _bits(got[1]) == _bits((msg.point.x, msg.point.y, msg.point.z))


U32 = st.integers(0, 2 ** 32 - 1)


@given(st.lists(st.tuples(TEXT, U32, U32), max_size=3), U32, st.lists(DOUBLES, max_size=9))
def test_float64_multi_array_reads_as_rclpy_does(dims, offset, values):
    data = bytes(serialize_message(_multi_array(dims, offset, values)))
    assert _bits(wire.read_float64_array(data)) == _bits(
        tuple(deserialize_message(data, Float64MultiArray).data))


def test_reader_rereads_names_when_they_change():
    reader = wire.JointStateReader()
    messages = [_joint_state((1, 0), '', names, [0.1] * len(names), [0.2] * len(names), [])
                for names in (['a', 'b'], ['a', 'c'], ['ab'], ['a', 'b'], ['a', 'b', 'c'])]
    for msg in messages * 2:
        sample = reader.read(bytes(serialize_message(msg)))
        assert sample.names == tuple(msg.name)
        assert sample.position == tuple(msg.position)


@pytest.mark.parametrize('kind', ['joint_state', 'imu', 'odometry', 'point', 'array'])
def test_every_truncation_is_refused(kind):
    if kind == 'joint_state':
        msg = _joint_state((3, 5), 'base', ['left_hip', 'left_knee'], [0.1, 0.2],
                           [0.3, 0.4], [0.5, 0.6])
        read = wire.JointStateReader().read
    elif kind == 'imu':
        msg = _imu((3, 5), 'imu_link', [float(i) for i in range(37)])
        read = wire.read_imu
    elif kind == 'odometry':
        msg = _odometry((3, 5), 'world', 'com', [float(i) for i in range(85)])
        read = wire.read_odometry
    elif kind == 'point':
        msg = _point_stamped((3, 5), 'world', [1.0, 2.0, 3.0])
        read = wire.read_point_stamped
    else:
        msg = _multi_array([('hips', 2, 4), ('x', 1, 1)], 0, [1.0, 2.0, 3.0, 4.0])
        read = wire.read_float64_array
    data = bytes(serialize_message(msg))
    for end in range(len(data)):
        with pytest.raises(wire.WireFormatError):
            read(data[:end])


def test_not_plain_little_endian_cdr_falls_back_to_rclpy():
    # A big-endian buffer, as a big-endian machine's middleware would send it
    # (written by rosbags, an independent CDR writer): rclpy reads it.
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    Time = store.types['builtin_interfaces/msg/Time']
    Header = store.types['std_msgs/msg/Header']
    Quaternion = store.types['geometry_msgs/msg/Quaternion']
    Vector3 = store.types['geometry_msgs/msg/Vector3']
    import numpy
    msg = store.types['sensor_msgs/msg/Imu'](
        header=Header(stamp=Time(sec=7, nanosec=250_000_000), frame_id='imu_link'),
        orientation=Quaternion(x=0.0, y=0.1, z=0.0, w=math.sqrt(0.99)),
        orientation_covariance=numpy.zeros(9),
        angular_velocity=Vector3(x=0.0, y=0.5, z=0.0),
        angular_velocity_covariance=numpy.zeros(9),
        linear_acceleration=Vector3(x=0.0, y=0.0, z=9.81),
        linear_acceleration_covariance=numpy.zeros(9))
    data = bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/Imu', little_endian=False))
    with pytest.raises(wire.WireFormatError, match='not little-endian'):
        wire.read_imu(data)
    sample = wire.imu_sample_from_bytes(data)
    assert sample.stamp == 7.25 and sample.frame_id == 'imu_link'
    assert sample.orientation_xyzw == (0.0, 0.1, 0.0, math.sqrt(0.99))
    assert sample.angular_velocity == (0.0, 0.5, 0.0)


def test_unreadable_bytes_raise_what_the_sensor_input_counts():
    # Neither the reader nor rclpy can read these: the fallback raises rclpy's
    # RMWError (a RuntimeError), which SensorInput counts as malformed.
    garbage = b'\x00\x07' + bytes(range(40))
    with pytest.raises(RuntimeError):
        wire.imu_sample_from_bytes(garbage)
    with pytest.raises(RuntimeError):
        wire.joint_sample_from_bytes(garbage, wire.JointStateReader())
    with pytest.raises(wire.WireFormatError, match='expected bytes'):
        wire.read_imu('not bytes')


def test_the_observers_messages_fall_back_to_rclpy_when_not_plain_cdr():
    # Big-endian buffers written by rosbags (an independent CDR writer): the
    # readers refuse them, the *_from_bytes functions read them with rclpy.
    from rosbags.typesys import get_typestore, Stores
    import numpy
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    header = T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=7, nanosec=250_000_000), frame_id='world')
    vector = T['geometry_msgs/msg/Vector3']
    odometry = T['nav_msgs/msg/Odometry'](
        header=header, child_frame_id='com',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](
            pose=T['geometry_msgs/msg/Pose'](
                position=T['geometry_msgs/msg/Point'](x=0.1, y=0.0, z=0.4),
                orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.2, z=0.0, w=0.9)),
            covariance=numpy.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](
            twist=T['geometry_msgs/msg/Twist'](linear=vector(x=0.3, y=0.0, z=0.0),
                                               angular=vector(x=0.0, y=-0.5, z=0.0)),
            covariance=numpy.zeros(36)))
    point = T['geometry_msgs/msg/PointStamped'](
        header=header, point=T['geometry_msgs/msg/Point'](x=1.0, y=2.0, z=3.0))
    array = T['std_msgs/msg/Float64MultiArray'](
        layout=T['std_msgs/msg/MultiArrayLayout'](
            dim=[T['std_msgs/msg/MultiArrayDimension'](label='hips', size=2, stride=2)],
            data_offset=0),
        data=numpy.array([4.0, -5.0]))
    cases = [(odometry, 'nav_msgs/msg/Odometry', wire.read_odometry, wire.odometry_from_bytes,
              (7.25, (0.1, 0.0, 0.4), (0.0, 0.2, 0.0, 0.9), (0.3, 0.0, 0.0), (0.0, -0.5, 0.0))),
             (point, 'geometry_msgs/msg/PointStamped', wire.read_point_stamped,
              wire.point_stamped_from_bytes, (7.25, (1.0, 2.0, 3.0))),
             (array, 'std_msgs/msg/Float64MultiArray', wire.read_float64_array,
              wire.float64_array_from_bytes, (4.0, -5.0))]
    for msg, name, read, from_bytes, expected in cases:
        big = bytes(store.serialize_cdr(msg, name, little_endian=False))
        little = bytes(store.serialize_cdr(msg, name))
        with pytest.raises(wire.WireFormatError, match='not little-endian'):
            read(big)
        assert from_bytes(big) == expected == read(little) == from_bytes(little), name
