"""
Checks of the numbers that go into or come out of the bridge's ROS messages.

:class:`MessageConversionError` names the bad value; the helpers turn arrays,
sequences and scalars into plain floats for message fields.
"""

import math

from sim_bridge.errors import InvalidSimInput


class MessageConversionError(InvalidSimInput):
    """An observation or disturbance could not be converted; names the bad value."""


def float_list(values, name: str) -> list:
    """Return ``values`` (a sequence or an array) as a list of floats."""
    try:
        return [float(v) for v in (values.tolist() if hasattr(values, 'tolist') else values)]
    except (TypeError, ValueError) as exc:
        raise MessageConversionError(f'{name} is not a sequence of numbers: {exc}') from exc


def finite_floats(values, size: int, name: str) -> list:
    """Return ``values`` as a list of ``size`` finite floats."""
    out = float_list(values, name)
    if len(out) != size:
        raise MessageConversionError(f'{name} must have {size} values, got {len(out)}')
    if not all(map(math.isfinite, out)):
        raise MessageConversionError(f'{name} {out!r} has non-finite values')
    return out


def finite_float(value, name: str) -> float:
    """Return ``value`` as a finite float."""
    value = float(value)
    if not math.isfinite(value):
        raise MessageConversionError(f'{name} = {value} is not finite')
    return value
