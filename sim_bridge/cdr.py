"""
Serialized (CDR) bytes of a stamped message, written by hand.

Why by hand: the bridge publishes four state messages every millisecond, and
rclpy's ``publish`` of a message object converts every field to C first (the
Odometry's two ``float64[36]`` covariances and the Imu's three ``float64[9]``
through numpy), after the bridge has filled the object field by field.
Measured on the live simulator (cProfile, 2026-12-17): building the
messages took ~200 us per control period and a publish of an Odometry object
~130-160 us against ~75-80 us for the same message as bytes, for a
``sim_bridge`` at 75-90 % of a core whose budget is 50 %.  rclpy has no
faster serializer of its own (``serialize_message`` converts the same way),
so the bytes are written here and published as they are (``Publisher.publish``
takes ``bytes``).

The format is the layout rclpy's serializer writes on this little-endian
machine, and what :mod:`hip_reflex.nodes.wire` reads: plain CDR (XCDR1), a
4-byte encapsulation header ``00 01 00 00``, then the fields in declaration
order, each aligned to its size (8 for float64) relative to the end of that
header; a string is a uint32 length (with its NUL) and its bytes, a sequence
a uint32 count and its items, a fixed array its items only.  Padding bytes
are zeros and nothing trails the last field (rclpy leaves whatever its
buffer held in the padding and may report a few bytes of slack as length).
``test/test_bridge_messages.py`` checks, for any content, that rclpy reads
every message back as the message it stands for and that rosbags, an
independent CDR implementation, writes exactly the same bytes.

A stamped message here is ``header.stamp``, then strings and string
sequences that do not change from one message to the next (frame ids, joint
names: written once into :attr:`StampedLayout.constant`), then float64 values
and float64 sequences (packed per message by :attr:`StampedLayout.values`).
"""

import struct
from typing import Sequence

__all__ = ['ENCAPSULATION', 'StampedLayout']

#: Little-endian plain CDR, no options.
ENCAPSULATION = b'\x00\x01\x00\x00'
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: sec, nanosec
_UINT32 = struct.Struct('<I')


def _padding(pos: int, size: int) -> int:
    """Bytes that move ``pos`` (from the end of the encapsulation) to a multiple of ``size``."""
    return -pos % size


class StampedLayout:
    """
    The bytes of one message shape: a header, constant strings, then float64 values.

    Parameters
    ----------
    strings : sequence of str
        The strings after the stamp, in declaration order (``header.frame_id``
        first, then e.g. ``child_frame_id``).
    string_sequence : sequence of str, optional
        A ``string[]`` after them (``JointState.name``).
    doubles : int
        A run of float64 fields after the strings (fixed arrays and scalars
        alike), or 0.
    double_sequences : sequence of int
        The lengths of the ``float64[]`` sequences after that run.

    """

    def __init__(self, strings: Sequence[str], string_sequence: Sequence[str] = None,
                 doubles: int = 0, double_sequences: Sequence[int] = ()):
        pos = _STAMP.size
        constant = bytearray()

        def add_string(text):
            nonlocal pos
            data = text.encode('utf-8') + b'\x00'
            pad = _padding(pos, 4)
            constant.extend(b'\x00' * pad + _UINT32.pack(len(data)) + data)
            pos += pad + 4 + len(data)

        for text in strings:
            add_string(text)
        if string_sequence is not None:
            pad = _padding(pos, 4)
            constant.extend(b'\x00' * pad + _UINT32.pack(len(string_sequence)))
            pos += pad + 4
            for text in string_sequence:
                add_string(text)
        fmt = '<'
        if doubles:
            pad = _padding(pos, 8)
            fmt += f'{pad}x{doubles}d'
            pos += pad + 8 * doubles
        for count in double_sequences:
            pad = _padding(pos, 4)
            fmt += f'{pad}xI'
            pos += pad + 4
            if count:
                pad = _padding(pos, 8)
                fmt += f'{pad}x{count}d'
                pos += pad + 8 * count
        #: The strings' bytes (with their alignment), the same in every message.
        self.constant = bytes(constant)
        #: The values' format (alignment included): ``values.pack(*numbers)``.
        self.values = struct.Struct(fmt)

    def serialize(self, sec: int, nanosec: int, numbers) -> bytes:
        """Return the message of stamp ``(sec, nanosec)`` with ``numbers`` for the values."""
        return (ENCAPSULATION + _STAMP.pack(sec, nanosec) + self.constant
                + self.values.pack(*numbers))
