"""
One ROS parameter as plain data: name, default, documentation, range (ROS-free).

:class:`ParamSpec` is the one parameter-spec mechanism of both packages: the
reflex nodes' tables (:mod:`hip_reflex.nodes.params` and the nodes) and the
simulator bridge's (:mod:`sim_bridge.bridge_config`).  It validates one value
on its own (:meth:`ParamSpec.check`) and builds the ``ParameterDescriptor``
that ``ros2 param describe`` shows (:meth:`ParamSpec.descriptor`; the only
method that needs ROS, imported when called), so the tables stay plain data
that the YAML files, the docs and the tests are checked against.
:func:`dotted_parameters` reads a params file's nested section as ROS names.
"""

from dataclasses import dataclass
import math
from typing import Any, Mapping, Optional, Tuple

from hip_reflex.errors import InvalidInput

__all__ = ['ParameterRejected', 'ParamSpec']


class ParameterRejected(InvalidInput):
    """A parameter value (or a combination of them) is not acceptable."""


# Largest value accepted by an unbounded-above range (FloatingPointRange needs a number).
_BIG = 1.0e9


@dataclass(frozen=True)
class ParamSpec:
    """
    One ROS parameter: name, default, documentation and admissible range.

    Attributes
    ----------
    name : str
        Parameter name (dots for groups, e.g. ``detection.s_enter``).
    default : Any
        Default value; its Python type fixes the ROS parameter type (floats
        must be written with a decimal point, in code and in YAML).
    description : str
        What it is; the units are appended from ``units``.
    units : str
        SI units, ``'-'`` when dimensionless.
    low, high : float or int, optional
        Inclusive range for scalar numbers (``None``: unbounded on that side).
    length : int, optional
        Required length for array parameters.
    choices : tuple of str, optional
        Allowed string values.
    read_only : bool
        True if it cannot change after start-up.

    """

    name: str
    default: Any
    description: str
    units: str = '-'
    low: Optional[float] = None
    high: Optional[float] = None
    length: Optional[int] = None
    choices: Optional[Tuple[str, ...]] = None
    read_only: bool = False

    def descriptor(self):
        """Build the rcl_interfaces ParameterDescriptor: description with units, range, choices."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        text = f'{self.description} [{self.units}]' if self.units else self.description
        if self.low is not None or self.high is not None:
            text += f' (range {self.low if self.low is not None else "-inf"} .. ' \
                f'{self.high if self.high is not None else "inf"})'
        descriptor = ParameterDescriptor(name=self.name, description=text,
                                         read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if isinstance(self.default, bool):
            return descriptor
        if isinstance(self.default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.low if self.low is not None else -_BIG),
                to_value=float(self.high if self.high is not None else _BIG), step=0.0)]
        elif isinstance(self.default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.low if self.low is not None else -2**31),
                to_value=int(self.high if self.high is not None else 2**31 - 1), step=1)]
        return descriptor

    def check(self, value: Any) -> None:
        """Validate one value on its own; raise ParameterRejected naming the parameter."""
        if isinstance(self.default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ParameterRejected(f'{self.name} must be a finite number, got {value!r}')
            self._check_range(value)
        elif isinstance(self.default, int) and not isinstance(self.default, bool):
            self._check_range(value)
        elif self.choices and value not in self.choices:
            raise ParameterRejected(f'{self.name} must be one of {list(self.choices)}, '
                                    f'got {value!r}')
        elif isinstance(self.default, (list, tuple)):
            values = list(value)
            if self.length is not None and len(values) != self.length:
                raise ParameterRejected(
                    f'{self.name} must have {self.length} entries, got {len(values)}')
            for item in values:
                if isinstance(item, float) and not math.isfinite(item):
                    raise ParameterRejected(f'{self.name} entries must be finite, got {value!r}')
                if isinstance(item, float):
                    self._check_range(item)

    def _check_range(self, value: float) -> None:
        if self.low is not None and value < self.low:
            raise ParameterRejected(f'{self.name} must be >= {self.low}, got {value!r}')
        if self.high is not None and value > self.high:
            raise ParameterRejected(f'{self.name} must be <= {self.high}, got {value!r}')


def dotted_parameters(section: Mapping[str, Any], prefix: str = '') -> dict:
    """
    Return the ROS parameter names of a nested params-file section, ``{'a.b': value}``.

    ``{'robot': {'trunk_mass': 20.0}}`` (a ``ros__parameters`` section as YAML
    nests it) becomes ``{'robot.trunk_mass': 20.0}``; lists stay values.
    """
    out = {}
    for key, value in section.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(dotted_parameters(value, name + '.'))
        else:
            out[name] = value
    return out
