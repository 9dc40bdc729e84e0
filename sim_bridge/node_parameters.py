"""
The ``sim_bridge`` node's parameters on the ROS side: descriptors and declaration.

:func:`parameter_descriptor` is what ``ros2 param describe`` shows for a
:class:`~sim_bridge.bridge_config.ParameterSpec` (description, read-only flag,
choices, numeric range); :func:`declare_node_parameters` declares them all on
the node, in the order the robot model's cross-checks need.
"""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from sim_bridge.bridge_config import BRIDGE_PARAMETERS, ParameterSpec


def parameter_descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Build the rcl_interfaces ParameterDescriptor of a spec."""
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.choices:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    if spec.minimum is not None and spec.maximum is not None:
        if isinstance(spec.default, int) and not isinstance(spec.default, bool):
            desc.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                               to_value=int(spec.maximum), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    return desc


def declare_node_parameters(node, sim_specs: dict, accepted: dict) -> None:
    """
    Declare the bridge parameters, then the robot-model ones, on ``node``.

    Each robot value the node accepts is entered into ``accepted`` (by name) as
    it is declared, so that the node's on-set callback checks every next one
    against those.
    """
    for spec in BRIDGE_PARAMETERS:
        node.declare_parameter(spec.name, spec.default, parameter_descriptor(spec))
    # com_height last: its cross-check against the leg lengths sees their final values.
    for name in sorted(sim_specs, key=lambda n: n == 'robot.com_height'):
        spec = sim_specs[name]
        value = node.declare_parameter(name, spec.default, parameter_descriptor(spec)).value
        accepted[name] = value
