"""
Messages read straight from their serialized (CDR) bytes.

The sensor subscriptions are raw (``raw=True``): rclpy hands the callback the
message as the middleware received it, and this module reads the fields the
estimator uses into its samples.  Why by hand: turning the bytes into
rclpy's message objects costs ~63 us per ``sensor_msgs/Imu`` and ~32 us per
``sensor_msgs/JointState`` here (the generated classes build every field
twice, the Imu's three covariance arrays as numpy arrays); rosbags'
``deserialize_cdr`` takes ~20 us each; this reader ~3 us for both.  At
1 kHz that is 9 % of a core, a quarter of the reflex's CPU budget.

The format read is little-endian plain CDR (XCDR1, what rmw_fastrtps and
rmw_cyclonedds write for ROS 2 types on x86 and ARM): a 4-byte encapsulation
header ``00 01``, then the fields in declaration order, each aligned to its size
(8 for float64) relative to the end of that header; a string is a uint32
length (with its NUL) and the bytes; a sequence a uint32 count and the items;
fixed arrays have no count.  Anything else (big-endian or another
encapsulation, a truncated or inconsistent buffer) raises :class:`WireFormatError`, and the
caller falls back to rclpy's own deserialization
(:func:`joint_sample_from_bytes`, :func:`imu_sample_from_bytes` do that), so
a message this reader does not know is still read exactly as rclpy reads it.

The same reader serves the evaluation's observer (``hip_reflex.eval``): the
simulator's ground truth (``nav_msgs/Odometry``, ~60 us per message as an
rclpy object), its foot (``geometry_msgs/PointStamped``) and the effort
commands (``std_msgs/Float64MultiArray``), each at 1 kHz: as message objects
they cost the observer half a core (measured: 52 % against 27 % raw) on the
machine whose reflex and simulator it watches.
"""

import functools
import struct

from geometry_msgs.msg import PointStamped
from hip_reflex.errors import InvalidInput
from hip_reflex.estimation.samples import ImuSample, JointSample
from hip_reflex.nodes import conversions
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

__all__ = ['WireFormatError', 'JointStateReader', 'read_float64_array', 'read_imu',
           'read_odometry', 'read_point_stamped', 'float64_array_from_bytes',
           'imu_sample_from_bytes', 'joint_sample_from_bytes', 'odometry_from_bytes',
           'point_stamped_from_bytes']

_ORIGIN = 4  # alignment is relative to the end of the encapsulation header
_CDR_LE = b'\x00\x01'  # the encapsulation kind read here
_UINT32 = struct.Struct('<I')
#: A header up to its frame_id's characters: stamp.sec, stamp.nanosec, frame_id's length.
_HEADER = struct.Struct('<iII')
#: Imu after the header: orientation (4), its covariance (9), angular velocity
#: (3), its covariance (9), linear acceleration (3), its covariance (9).
_IMU_BODY = struct.Struct('<37d')
#: Odometry's pose (position 3, orientation 4) and, after its covariance (36),
#: the twist (linear 3, angular 3).
_POSE = struct.Struct('<7d')
_TWIST = struct.Struct('<6d')
_POINT = struct.Struct('<3d')


class WireFormatError(InvalidInput):
    """The bytes are not a plain-CDR message of the expected type."""


def _check_kind(data):
    if not isinstance(data, (bytes, bytearray)):
        raise WireFormatError(f'expected bytes, got {type(data).__name__}')
    if data[:2] != _CDR_LE:
        raise WireFormatError(f'not little-endian plain CDR: encapsulation '
                              f'{bytes(data[:2]).hex()!r}')


def _reader(what):
    """
    Decorate the reader of one message type (``what``: 'an Imu', ...).

    The decorated reader checks the encapsulation first, and turns a buffer
    that ends too soon or holds bad text into :class:`WireFormatError`.
    """
    def decorate(read):
        @functools.wraps(read)
        def checked(data):
            _check_kind(data)
            try:
                return read(data)
            except (struct.error, UnicodeDecodeError) as exc:
                raise WireFormatError(f'not {what}: {exc}') from None
        return checked
    return decorate


def _aligned(pos, size):
    """Return ``pos`` moved up to a multiple of ``size`` from the origin."""
    return pos + (-(pos - _ORIGIN) % size)


def _header(data):
    """Read a ``std_msgs/Header``; return (stamp [s], frame_id, position after it)."""
    sec, nanosec, length = _HEADER.unpack_from(data, _ORIGIN)
    return (conversions.seconds(sec, nanosec), _text(data, _ORIGIN + 12, length),
            _ORIGIN + 12 + length)


def _text(data, pos, length):
    """Return the CDR string of ``length`` bytes (with its NUL) at ``pos``."""
    end = pos + length
    if length == 0 or end > len(data) or data[end - 1] != 0:
        raise WireFormatError(f'bad string of length {length} at byte {pos}')
    return data[pos:end - 1].decode('utf-8')


def _string(data, pos):
    """Read the CDR string at ``pos`` (aligned to 4 first); return (text, position after)."""
    pos = _aligned(pos, 4)
    length, = _UINT32.unpack_from(data, pos)
    return _text(data, pos + 4, length), pos + 4 + length


def _doubles(data, pos):
    """Read a ``float64[]`` sequence at ``pos``; return (tuple of float, position after)."""
    pos = _aligned(pos, 4)
    count, = _UINT32.unpack_from(data, pos)
    pos += 4
    if count == 0:
        return (), pos
    pos = _aligned(pos, 8)
    if pos + 8 * count > len(data):
        raise WireFormatError(f'a float64[{count}] runs past the end of the buffer')
    return struct.unpack_from(f'<{count}d', data, pos), pos + 8 * count


class JointStateReader:
    """
    Reads serialized ``sensor_msgs/JointState`` messages (one per subscription).

    A robot sends the same joint names in every message: their bytes are kept,
    and a message whose names section matches them reuses the names read
    before instead of decoding them again.
    """

    def __init__(self):
        self._names_bytes = None
        self._names = ()

    def read(self, data) -> JointSample:
        """
        Return the :class:`JointSample` of one serialized JointState.

        Raises
        ------
        WireFormatError
            If ``data`` is not a plain-CDR JointState.

        """
        _check_kind(data)
        try:
            stamp, _, pos = _header(data)
            pos = _aligned(pos, 4)
            known = self._names_bytes
            if known is not None and data.startswith(known, pos):
                names = self._names
                pos += len(known)
            else:
                start = pos
                names, pos = self._read_names(data, pos)
                self._names_bytes, self._names = bytes(data[start:pos]), names
            position, pos = _doubles(data, pos)
            velocity, pos = _doubles(data, pos)
            effort, pos = _doubles(data, pos)
        except (struct.error, UnicodeDecodeError) as exc:
            raise WireFormatError(f'not a JointState: {exc}') from None
        return JointSample(stamp=stamp, names=names, position=position, velocity=velocity,
                           effort=effort)

    @staticmethod
    def _read_names(data, pos):
        count, = _UINT32.unpack_from(data, pos)
        pos += 4
        if 4 * count > len(data):
            raise WireFormatError(f'{count} joint names cannot fit in {len(data)} bytes')
        names = []
        for _ in range(count):
            name, pos = _string(data, pos)
            names.append(name)
        return tuple(names), pos


@_reader('an Imu')
def read_imu(data) -> ImuSample:
    """
    Return the :class:`ImuSample` of one serialized ``sensor_msgs/Imu``.

    Raises
    ------
    WireFormatError
        If ``data`` is not a plain-CDR Imu.

    """
    stamp, frame_id, pos = _header(data)
    v = _IMU_BODY.unpack_from(data, _aligned(pos, 8))
    return ImuSample(stamp=stamp, orientation_xyzw=v[0:4], angular_velocity=v[13:16],
                     linear_acceleration=v[25:28], frame_id=frame_id)


@_reader('an Odometry')
def read_odometry(data):
    """
    Read a serialized ``nav_msgs/Odometry``.

    Returns
    -------
    tuple
        ``(stamp [s], position (x, y, z), orientation (x, y, z, w), linear
        velocity (x, y, z), angular velocity (x, y, z))``; the covariances and
        frame ids are skipped.

    Raises
    ------
    WireFormatError
        If ``data`` is not a plain-CDR Odometry.

    """
    stamp, _, pos = _header(data)
    pos = _aligned(_string(data, pos)[1], 8)  # after child_frame_id
    if pos + 8 * (7 + 36 + 6 + 36) > len(data):  # the twist's covariance included
        raise WireFormatError(f'an Odometry runs past the end of its {len(data)} bytes')
    pose = _POSE.unpack_from(data, pos)
    twist = _TWIST.unpack_from(data, pos + 8 * (7 + 36))
    return stamp, pose[0:3], pose[3:7], twist[0:3], twist[3:6]


@_reader('a PointStamped')
def read_point_stamped(data):
    """
    Read a serialized ``geometry_msgs/PointStamped``: ``(stamp [s], (x, y, z))``.

    Raises
    ------
    WireFormatError
        If ``data`` is not a plain-CDR PointStamped.

    """
    stamp, _, pos = _header(data)
    return stamp, _POINT.unpack_from(data, _aligned(pos, 8))


@_reader('a Float64MultiArray')
def read_float64_array(data):
    """
    Read a serialized ``std_msgs/Float64MultiArray``: its ``data`` as a tuple.

    Raises
    ------
    WireFormatError
        If ``data`` is not a plain-CDR Float64MultiArray.

    """
    count, = _UINT32.unpack_from(data, _ORIGIN)  # layout.dim
    if 12 * count > len(data):
        raise WireFormatError(f'{count} dimensions cannot fit in {len(data)} bytes')
    pos = _ORIGIN + 4
    for _ in range(count):  # label, size, stride
        pos = _aligned(_string(data, pos)[1], 4) + 8
    return _doubles(data, pos + 4)[0]  # after layout.data_offset


def joint_sample_from_bytes(data, reader: JointStateReader) -> JointSample:
    """Return the :class:`JointSample` of serialized JointState bytes (rclpy if not CDR)."""
    try:
        return reader.read(data)
    except WireFormatError:
        return conversions.joint_sample_from_msg(deserialize_message(data, JointState))


def imu_sample_from_bytes(data) -> ImuSample:
    """Return the :class:`ImuSample` of serialized Imu bytes (rclpy if not CDR)."""
    try:
        return read_imu(data)
    except WireFormatError:
        return conversions.imu_sample_from_msg(deserialize_message(data, Imu))


def odometry_from_bytes(data):
    """Return :func:`read_odometry` of serialized Odometry bytes (rclpy if not CDR)."""
    try:
        return read_odometry(data)
    except WireFormatError:
        msg = deserialize_message(data, Odometry)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return (conversions.stamp_to_seconds(msg.header.stamp), (p.x, p.y, p.z),
            (q.x, q.y, q.z, q.w), (v.x, v.y, v.z), (w.x, w.y, w.z))


def point_stamped_from_bytes(data):
    """Return :func:`read_point_stamped` of serialized PointStamped bytes (rclpy if not CDR)."""
    try:
        return read_point_stamped(data)
    except WireFormatError:
        msg = deserialize_message(data, PointStamped)
    return conversions.stamp_to_seconds(msg.header.stamp), (msg.point.x, msg.point.y,
                                                            msg.point.z)


def float64_array_from_bytes(data):
    """Return :func:`read_float64_array` of serialized bytes (rclpy if not CDR)."""
    try:
        return read_float64_array(data)
    except WireFormatError:
        return tuple(deserialize_message(data, Float64MultiArray).data)
