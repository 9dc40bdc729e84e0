"""
ROS parameters of the reflex nodes: descriptors, validation, frozen configs.

Every node declares its parameters through :class:`ValidatedParameters`:

1. an on-set-parameters callback is registered *before* the parameters are
   declared, so values coming from YAML or ``--ros-args -p`` are validated at
   start-up exactly as later changes are;
2. each parameter carries a ``ParameterDescriptor`` with a description that
   states its units and a ``FloatingPointRange`` / ``IntegerRange`` (rclpy
   enforces the range and names the parameter when it refuses a value);
3. once all are declared, and on every later change, the whole set is turned
   into the node's frozen config dataclass by a ``build`` function; a
   ``ValueError`` from it refuses the change with a reason naming the
   parameter(s), and the old values (and config) are kept.

The parameter *tables* (``ROBOT_SPECS``, ``TICK_SPECS`` ...) are plain data
(:class:`hip_reflex.param_spec.ParamSpec`, re-exported here), so the YAML
file, the docs and the tests can all be checked against them.
"""

from dataclasses import dataclass
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Tuple

from hip_reflex.model.robot_model import JOINT_ROLES, RobotModel
from hip_reflex.param_spec import ParameterRejected, ParamSpec
from rcl_interfaces.msg import SetParametersResult

# --------------------------------------------------------------------------- tables
#: The robot model, shared by every node (YAML section ``/**``). ``field`` of
#: :class:`hip_reflex.model.robot_model.RobotModel` in ``ROBOT_FIELDS``.
ROBOT_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('joints', list(JOINT_ROLES),
              'Joint names in command order: left hip, left knee, right hip, right knee; '
              'data[i] of the effort command is the effort of joints[i]', '-', length=4),
    ParamSpec('trunk_mass', 20.0, 'Trunk mass', 'kg', 0.01, 1000.0),
    ParamSpec('trunk_inertia', 1.6, 'Trunk pitch inertia about its CoM (LIPFM J)',
              'kg m^2', 1.0e-4, 1000.0),
    ParamSpec('thigh_length', 0.25, 'Hip-to-knee length', 'm', 0.01, 5.0),
    ParamSpec('shank_length', 0.25, 'Knee-to-foot-centre length', 'm', 0.01, 5.0),
    ParamSpec('thigh_mass', 0.45, 'Mass of one thigh', 'kg', 1.0e-4, 100.0),
    ParamSpec('shank_mass', 0.45, 'Mass of one shank', 'kg', 1.0e-4, 100.0),
    ParamSpec('foot_radius', 0.02, 'Radius of the point foot sphere', 'm', 1.0e-4, 1.0),
    ParamSpec('com_height', 0.4, 'Standing whole-robot CoM height z0 above the ground',
              'm', 0.01, 5.0),
    ParamSpec('tau_max', 20.0, 'Total hip torque limit on the trunk (both hips; each hip '
              'joint gets tau_max/2)', 'N m', 1.0e-3, 10000.0),
    ParamSpec('knee_torque_limit', 50.0, 'Effort limit of each knee joint', 'N m',
              1.0e-3, 10000.0),
    ParamSpec('gravity', 9.81, 'Gravitational acceleration', 'm/s^2', 0.1, 100.0),
)
#: ROS parameter name -> RobotModel attribute.
ROBOT_FIELDS: Dict[str, str] = {
    'joints': 'joint_names', 'trunk_mass': 'trunk_mass', 'trunk_inertia': 'trunk_inertia',
    'thigh_length': 'thigh_length', 'shank_length': 'shank_length',
    'thigh_mass': 'thigh_mass', 'shank_mass': 'shank_mass', 'foot_radius': 'foot_radius',
    'com_height': 'com_height', 'tau_max': 'hip_torque_limit',
    'knee_torque_limit': 'knee_torque_limit', 'gravity': 'gravity',
}

#: The control tick (every node that subscribes the sensors itself).
TICK_SPECS: Tuple[ParamSpec, ...] = (
    ParamSpec('control_rate', 1000.0, 'Upper bound of the command rate; a /joint_states '
              'message closer than 0.9/control_rate to the last tick is skipped; also the '
              'stale watchdog rate (at most 5 checks per sensor_timeout)', 'Hz', 1.0, 10000.0),
    ParamSpec('sensor_timeout', 0.05, 'No /joint_states or /imu/data for this long (steady '
              'clock) means STALE: the safe command goes out', 's', 1.0e-3, 10.0),
)


def robot_model_from(values: Mapping[str, Any]) -> RobotModel:
    """
    Build the :class:`RobotModel` from the ROS parameter values.

    Raises
    ------
    ParameterRejected
        Naming the ROS parameter(s) involved.

    """
    kwargs = {ROBOT_FIELDS[name]: values[name] for name in ROBOT_FIELDS if name in values}
    kwargs['joint_names'] = tuple(kwargs.get('joint_names', JOINT_ROLES))
    try:
        return RobotModel(**kwargs)
    except ValueError as exc:
        text = str(exc)
        for param, field_name in ROBOT_FIELDS.items():
            text = text.replace(field_name, param)
        raise ParameterRejected(f'robot model: {text}') from exc


@dataclass(frozen=True)
class TickConfig:
    """
    Control-tick settings.

    Attributes
    ----------
    control_rate : float
        Command-rate bound [Hz].
    sensor_timeout : float
        Sensor silence that means STALE [s].

    """

    control_rate: float
    sensor_timeout: float

    @property
    def min_tick_interval(self) -> float:
        """Smallest stamp difference between two ticks [s] (0.9 of the period)."""
        return 0.9 / self.control_rate


def tick_config_from(values: Mapping[str, Any]) -> TickConfig:
    """Build the :class:`TickConfig` from the ROS parameter values."""
    return TickConfig(control_rate=float(values['control_rate']),
                      sensor_timeout=float(values['sensor_timeout']))


# --------------------------------------------------------------------------- machinery
class ValidatedParameters:
    """
    Declare, validate and keep a node's parameters as a frozen config.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the parameters.
    specs : sequence of ParamSpec
        Every parameter of the node.
    build : callable
        ``build(values: dict) -> config``; raises ValueError (ideally
        :class:`ParameterRejected`) naming the parameter for a bad set.
    on_change : callable, optional
        Called with the new config after an accepted change (not at start-up).

    Raises
    ------
    rclpy.exceptions.InvalidParameterValueException
        At start-up, if a value (from YAML or the command line) is refused.
    ParameterRejected
        At start-up, if the values are individually fine but inconsistent.

    """

    def __init__(self, node, specs: Sequence[ParamSpec], build: Callable[[dict], Any],
                 on_change: Optional[Callable[[Any], None]] = None):
        self._node = node
        self._specs = {spec.name: spec for spec in specs}
        self._build = build
        self._on_change = on_change
        self._pending = None
        self._declared = False
        self.rejections = 0
        # Registered BEFORE declaring: start-up values go through the same check.
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_post_set)
        node.declare_parameters('', [(s.name, s.default, s.descriptor()) for s in specs])
        self.config = build(self.values())
        self._declared = True

    def values(self) -> Dict[str, Any]:
        """Return the current values of the declared parameters by name."""
        out = {}
        for name in self._specs:
            if self._node.has_parameter(name):
                out[name] = self._node.get_parameter(name).value
        return out

    def _on_set(self, parameters) -> SetParametersResult:
        if not any(p.name in self._specs for p in parameters):
            self._pending = None  # another group's parameters: this config is unchanged
            return SetParametersResult(successful=True)
        try:
            candidate = self.values()
            for parameter in parameters:
                spec = self._specs.get(parameter.name)
                if spec is not None:
                    spec.check(parameter.value)
                candidate[parameter.name] = parameter.value
            if self._declared:
                # Every parameter exists: validate the whole set (cross-field rules).
                self._pending = self._build(candidate)
            else:
                self._pending = None  # still declaring: __init__ builds the full set
        except ValueError as exc:
            self.rejections += 1
            self._pending = None
            names = ', '.join(p.name for p in parameters)
            reason = str(exc)
            if not any(p.name in reason for p in parameters):
                reason = f'{names}: {reason}'
            self._node.get_logger().warning(f'parameter change refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _on_post_set(self, parameters) -> None:
        if self._pending is None:
            return
        self.config, self._pending = self._pending, None
        if self._on_change is not None:
            self._on_change(self.config)
