"""
The ``sim_bridge`` node's parameters on the ROS side: descriptors and declaration.

:func:`declare_node_parameters` declares them all on the node with the
descriptor of each :class:`hip_reflex.param_spec.ParamSpec` (what ``ros2
param describe`` shows: description, read-only flag, choices, numeric range),
in the order the robot model's cross-checks need.
"""

from sim_bridge.bridge_config import BRIDGE_PARAMETERS


def declare_node_parameters(node, sim_specs: dict, accepted: dict) -> None:
    """
    Declare the bridge parameters, then the robot-model ones, on ``node``.

    Each robot value the node accepts is entered into ``accepted`` (by name) as
    it is declared, so that the node's on-set callback checks every next one
    against those.
    """
    for spec in BRIDGE_PARAMETERS:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())
    # com_height last: its cross-check against the leg lengths sees their final values.
    for name in sorted(sim_specs, key=lambda n: n == 'robot.com_height'):
        spec = sim_specs[name]
        value = node.declare_parameter(name, spec.default, spec.descriptor()).value
        accepted[name] = value
