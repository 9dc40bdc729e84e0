"""
The bridge node's parameters: specifications, validation, frozen config (ROS-free).

:data:`BRIDGE_PARAMETERS` lists every parameter of the ``sim_bridge`` node
that is not a robot-model parameter (those are ``robot.*`` and
``actuators.*``, see :mod:`sim_bridge.config` and :func:`sim_parameter_specs`).
Each is a :class:`hip_reflex.param_spec.ParamSpec` (the one parameter-spec
mechanism of both packages); the node turns it into an
``rcl_interfaces/ParameterDescriptor`` and validates every value with
:func:`validate_parameter` in its on-set-parameters callback, so values from
YAML files are checked at start-up as well as at run time.

The bridge parameters: ``mode`` (realtime | lockstep), ``joints``, ``gui``,
``hold_until_command``, ``command_timeout`` [s sim], ``lockstep_timeout`` [s
wall], ``push_duration`` [s sim], ``real_time_factor``, ``max_catch_up_steps``,
``control_period_steps``, ``clock_period_steps`` (``/clock`` every that many
steps, default 10), ``diagnostics_period`` [s wall], ``imu_frame_id``,
``world_frame_id``, ``com_frame_id``, ``initial_x`` / ``initial_x_dot`` /
``initial_theta`` / ``initial_theta_dot`` (perturbation at start and on every
reset), and the IMU variances.
"""

from dataclasses import dataclass, fields
import math
import re
from typing import Any, Mapping, Optional, Tuple

from hip_reflex.param_spec import ParamSpec
from sim_bridge.config import DEFAULT_JOINT_NAMES
from sim_bridge.errors import InvalidSimInput

DEFAULT_JOINTS = DEFAULT_JOINT_NAMES  # the robot's joints, in command order
MODES = ('realtime', 'lockstep')
JOINT_COUNT = 4


class BridgeParameterError(InvalidSimInput):
    """A bridge parameter value is invalid; the message names the parameter."""


def _spec(name: str, default: Any, description: str, *, read_only: bool = True,
          minimum: Optional[float] = None, maximum: Optional[float] = None,
          choices: Optional[Tuple[str, ...]] = None) -> ParamSpec:
    """Return a bridge parameter's spec: read-only unless said, units in the description."""
    return ParamSpec(name, default, description, units='', low=minimum, high=maximum,
                     choices=choices, read_only=read_only)


BRIDGE_PARAMETERS: Tuple[ParamSpec, ...] = (
    _spec('mode', 'realtime',
          "'realtime': physics paced by the wall clock (timer-driven), like a robot; "
          "'lockstep': after publishing the state of tick k, step once a command "
          'arrived or after lockstep_timeout (deterministic, faster than real time)',
          choices=MODES),
    _spec('joints', list(DEFAULT_JOINTS),
          'Joint names in command order (ros2_control JointGroupEffortController): '
          'data[i] of /effort_controller/commands is the effort [N m] of joints[i]; '
          'left hip, left knee, right hip, right knee'),
    _spec('gui', False, 'Open the PyBullet GUI (default headless DIRECT)'),
    _spec('hold_until_command', True,
          'Realtime mode: hold the robot at its start (or reset) state, as on a gantry, '
          'until the first valid effort command; time runs and the state is published. '
          'false: physics from the start, with zero efforts until a command'),
    _spec('command_timeout', 0.1,
          'Longest time the last valid effort command is held before the efforts '
          'go to zero [s, simulation time]',
          read_only=False, minimum=0.001, maximum=10.0),
    _spec('lockstep_timeout', 0.1,
          'Lockstep: step without a new command after this long [s, wall clock]',
          minimum=0.0001, maximum=10.0),
    _spec('push_duration', 0.1,
          'Duration of a /push wrench [s, simulation time]',
          read_only=False, minimum=0.001, maximum=10.0),
    _spec('real_time_factor', 1.0,
          'Realtime mode: simulated seconds per wall-clock second [-]',
          minimum=0.01, maximum=100.0),
    _spec('max_catch_up_steps', 20,
          'Realtime mode: most physics steps taken in one timer callback when '
          'behind; the rest is dropped [steps]',
          minimum=1, maximum=1000),
    _spec('control_period_steps', 1,
          'Physics steps per control period [steps]: the state topics are published '
          'once per period, and in lockstep each command (or timeout) advances one '
          'period; 1 = publish and exchange commands at the physics rate',
          minimum=1, maximum=100),
    _spec('clock_period_steps', 10,
          'Physics steps between /clock messages [steps] (and one at every reset): '
          'rclpy subscribes /clock in Python once per node, so 1 kHz /clock costs the '
          "reflex's four nodes ~13 % of a core; 1 = every step",
          minimum=1, maximum=1000),
    _spec('diagnostics_period', 0.5,
          'Period of /diagnostics [s, wall clock]', minimum=0.01, maximum=60.0),
    _spec('imu_frame_id', 'imu_link', 'frame_id of /imu/data (IMU at the trunk CoM)'),
    _spec('world_frame_id', 'world',
          'frame_id of /sim_bridge/ground_truth, and the only frame /push accepts '
          "(besides '')"),
    _spec('com_frame_id', 'com', 'child_frame_id of /sim_bridge/ground_truth'),
    _spec('initial_x', 0.0,
          'Initial and reset perturbation: CoM x relative to the foot [m]',
          read_only=False, minimum=-0.2, maximum=0.2),
    _spec('initial_x_dot', 0.0,
          'Initial and reset perturbation: CoM velocity [m/s]',
          read_only=False, minimum=-3.0, maximum=3.0),
    _spec('initial_theta', 0.0,
          'Initial and reset perturbation: trunk pitch [rad]',
          read_only=False, minimum=-1.3, maximum=1.3),
    _spec('initial_theta_dot', 0.0,
          'Initial and reset perturbation: trunk pitch rate [rad/s]',
          read_only=False, minimum=-10.0, maximum=10.0),
    _spec('imu_orientation_variance', 1e-6,
          'Diagonal of /imu/data orientation_covariance [rad^2]; -1 = unknown',
          read_only=False, minimum=-1.0, maximum=100.0),
    _spec('imu_angular_velocity_variance', 1e-6,
          'Diagonal of /imu/data angular_velocity_covariance [(rad/s)^2]; -1 = unknown',
          read_only=False, minimum=-1.0, maximum=100.0),
    _spec('imu_linear_acceleration_variance', 1e-4,
          'Diagonal of /imu/data linear_acceleration_covariance [(m/s^2)^2]; '
          '-1 = unknown',
          read_only=False, minimum=-1.0, maximum=100.0),
)

_SPECS = {spec.name: spec for spec in BRIDGE_PARAMETERS}


def validate_parameter(name: str, value: Any) -> None:
    """
    Check one bridge parameter value.

    Parameters
    ----------
    name : str
        A name from :data:`BRIDGE_PARAMETERS`.
    value : object
        The proposed value.

    Raises
    ------
    BridgeParameterError
        If the name is unknown or the value has the wrong type, is not
        finite, is outside the range or not one of the choices; the message
        names the parameter and the value.

    """
    spec = _SPECS.get(name)
    if spec is None:
        raise BridgeParameterError(f'unknown bridge parameter {name!r}')
    default = spec.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise BridgeParameterError(f'{name} must be a bool, got {value!r}')
    elif isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise BridgeParameterError(f'{name} must be a number, got {value!r}')
        if isinstance(default, int) and not isinstance(value, int):
            raise BridgeParameterError(f'{name} must be an integer, got {value!r}')
        if not math.isfinite(value):
            raise BridgeParameterError(f'{name} must be finite, got {value!r}')
        if spec.low is not None and value < spec.low:
            raise BridgeParameterError(f'{name} = {value!r} is below the minimum {spec.low}')
        if spec.high is not None and value > spec.high:
            raise BridgeParameterError(f'{name} = {value!r} is above the maximum {spec.high}')
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise BridgeParameterError(f'{name} must be a string, got {value!r}')
        if spec.choices is not None and value not in spec.choices:
            raise BridgeParameterError(f'{name} must be one of {spec.choices}, got {value!r}')
        if spec.choices is None and not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_/]*', value):
            raise BridgeParameterError(
                f'{name} = {value!r} is not a valid frame name (letters, digits, _ and /)')
    elif isinstance(default, list):
        _validate_joints(name, value)


def _validate_joints(name: str, value: Any) -> None:
    names = list(value) if isinstance(value, (list, tuple)) else None
    if names is None or not all(isinstance(n, str) for n in names):
        raise BridgeParameterError(f'{name} must be a list of strings, got {value!r}')
    if len(names) != JOINT_COUNT:
        raise BridgeParameterError(
            f'{name} must name the {JOINT_COUNT} joints (left hip, left knee, right hip, '
            f'right knee), got {len(names)}: {names!r}')
    if not all(names) or len(set(names)) != len(names):
        raise BridgeParameterError(f'{name} must be distinct non-empty names, got {names!r}')


@dataclass(frozen=True)
class BridgeConfig:
    """
    Validated values of :data:`BRIDGE_PARAMETERS` (see there for meaning and units).

    Raises
    ------
    BridgeParameterError
        From ``__post_init__`` if a value is invalid.

    """

    mode: str = 'realtime'
    joints: Tuple[str, ...] = DEFAULT_JOINTS
    gui: bool = False
    hold_until_command: bool = True
    command_timeout: float = 0.1  # [s] simulation time
    lockstep_timeout: float = 0.1  # [s] wall clock
    push_duration: float = 0.1  # [s] simulation time
    real_time_factor: float = 1.0  # [-]
    max_catch_up_steps: int = 20  # [steps]
    control_period_steps: int = 1  # [steps]
    clock_period_steps: int = 10  # [steps]
    diagnostics_period: float = 0.5  # [s] wall clock
    imu_frame_id: str = 'imu_link'
    world_frame_id: str = 'world'
    com_frame_id: str = 'com'
    initial_x: float = 0.0  # [m]
    initial_x_dot: float = 0.0  # [m/s]
    initial_theta: float = 0.0  # [rad]
    initial_theta_dot: float = 0.0  # [rad/s]
    imu_orientation_variance: float = 1e-6  # [rad^2]
    imu_angular_velocity_variance: float = 1e-6  # [(rad/s)^2]
    imu_linear_acceleration_variance: float = 1e-4  # [(m/s^2)^2]

    def __post_init__(self):
        """Validate every field with :func:`validate_parameter`."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'joints':
                validate_parameter(f.name, list(value))
                object.__setattr__(self, 'joints', tuple(value))
            else:
                validate_parameter(f.name, value)

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> 'BridgeConfig':
        """Build from a ``{parameter name: value}`` mapping (missing names: defaults)."""
        unknown = set(values) - set(_SPECS)
        if unknown:
            raise BridgeParameterError(f'unknown bridge parameter(s) {sorted(unknown)}')
        return cls(**dict(values))

    @property
    def initial_state(self) -> dict:
        """Keyword arguments of ``BipedPlant.reset`` (x, x_dot, theta, theta_dot)."""
        return {'x': self.initial_x, 'x_dot': self.initial_x_dot,
                'theta': self.initial_theta, 'theta_dot': self.initial_theta_dot}


def sim_parameter_specs() -> Tuple[ParamSpec, ...]:
    """
    Return read-only specs of the robot-model parameters ``robot.*`` and ``actuators.*``.

    Names, defaults and descriptions come from :class:`sim_bridge.config.SimConfig`
    (its ``to_dict`` layout and its numpydoc ``Attributes``), so the node
    exposes exactly what ``config/sim.yaml`` may set. ``robot.joint_names``
    must agree with the node's ``joints`` parameter. The robot parameters are
    read-only (the model is built once); their ranges are
    checked by ``SimConfig`` itself.
    """
    from sim_bridge.config import SeaParams, SimConfig
    robot_doc = _attribute_descriptions(SimConfig.__doc__ or '')
    sea_doc = _attribute_descriptions(SeaParams.__doc__ or '')
    layout = SimConfig().to_dict()
    specs = []
    for key, value in layout['robot'].items():
        if key == 'joint_names':
            specs.append(_spec(
                'robot.joint_names', value,
                'Joint names of the robot model; must equal the `joints` parameter '
                '(which orders the commands and /joint_states)'))
            continue
        text = robot_doc.get(key, '')
        if not text or text.startswith('['):
            text = f'{key.replace("_", " ")} {text}'.strip()
        specs.append(_spec(f'robot.{key}', value, text))
    specs.append(_spec('actuators.mode', layout['actuators']['mode'],
                       "Actuator model: 'sea' (series elastic) or 'ideal' "
                       '(joint torque = command)'))
    for joint in ('hip', 'knee'):
        for key, value in layout['actuators'][joint].items():
            specs.append(_spec(f'actuators.{joint}.{key}', value,
                               f'{joint} SEA: ' + sea_doc.get(key, key)))
    return tuple(specs)


def _attribute_descriptions(doc: str) -> dict:
    """Map field names to their description in a numpydoc ``Attributes`` section."""
    out = {}
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        match = re.match(r'^\s*([A-Za-z_][\w, ]*?)\s*:\s*\S.*$', line)
        if not match or i + 1 >= len(lines):
            continue
        text = []
        indent = len(line) - len(line.lstrip())
        for follow in lines[i + 1:]:
            if not follow.strip() or len(follow) - len(follow.lstrip()) <= indent:
                break
            text.append(follow.strip())
        if text:
            for name in match.group(1).split(','):
                out[name.strip()] = ' '.join(text)
    return out


def validate_sim_parameter(name: str, value: Any, accepted: Mapping[str, Any]) -> None:
    """
    Check a robot parameter against the ones accepted so far (SimConfig rules).

    Parameters
    ----------
    name : str
        A name from :func:`sim_parameter_specs`.
    value : object
        The proposed value.
    accepted : mapping
        The robot parameters accepted so far, by name.

    Raises
    ------
    BridgeParameterError
        If ``SimConfig`` rejects the value and names this very field; a
        conflict with a field declared later is reported when the config is
        built.

    """
    from sim_bridge.config import SimConfig, SimConfigError
    leaf = 'actuator_mode' if name == 'actuators.mode' else name.rsplit('.', 1)[-1]
    try:
        SimConfig.from_dict({**accepted, name: value})
    except SimConfigError as exc:
        # Only a complaint about this very field rejects it here; a conflict
        # with a field declared later is reported when the config is built.
        if re.search(rf'\b{re.escape(leaf)}\b', str(exc)):
            raise BridgeParameterError(f'{name}: {exc}') from exc


def validate_node_parameter(name: str, value: Any, sim_names, accepted: Mapping[str, Any]) -> None:
    """
    Check a value set on the ``sim_bridge`` node, whichever parameter it is.

    A robot-model parameter (in ``sim_names``) goes through
    :func:`validate_sim_parameter` against the ``accepted`` ones,
    ``use_sim_time`` must stay false, any other through :func:`validate_parameter`.

    Raises
    ------
    BridgeParameterError
        If the value is rejected; the message names the parameter.

    """
    if name in sim_names:
        validate_sim_parameter(name, value, accepted)
    elif name == 'use_sim_time':
        if value:
            raise BridgeParameterError('use_sim_time must stay false: sim_bridge publishes /clock')
    else:
        validate_parameter(name, value)
