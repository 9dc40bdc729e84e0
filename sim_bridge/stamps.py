"""
Simulation time in ROS messages: stamps, integer nanoseconds and ``/clock``.

The bridge counts its published time in integer nanoseconds; these turn
plant seconds into them and them into ``builtin_interfaces/Time``.
"""

import math

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sim_bridge.message_values import MessageConversionError

NANOSECONDS_PER_SECOND = 1_000_000_000


def stamp_from_nanoseconds(time_ns: int) -> Time:
    """Return a ``builtin_interfaces/Time`` for ``time_ns`` nanoseconds (>= 0)."""
    if int(time_ns) != time_ns or time_ns < 0:
        raise MessageConversionError(f'time_ns must be an integer >= 0, got {time_ns!r}')
    sec, nanosec = divmod(int(time_ns), NANOSECONDS_PER_SECOND)
    return Time(sec=sec, nanosec=nanosec)


def seconds_to_nanoseconds(time_s: float) -> int:
    """Round a time in seconds (finite, >= 0) to integer nanoseconds."""
    if not math.isfinite(time_s) or time_s < 0.0:
        raise MessageConversionError(f'time must be finite and >= 0 s, got {time_s!r}')
    return int(round(time_s * NANOSECONDS_PER_SECOND))


def clock_message(stamp: Time) -> Clock:
    """Return the ``rosgraph_msgs/Clock`` for a stamp."""
    return Clock(clock=stamp)
