"""
Configuration of the simulated SEA biped (frozen, validated dataclasses).

The defaults equal ``config/sim.yaml`` (section ``sim_bridge.ros__parameters``,
keys ``robot.*`` and ``actuators.*``); see ``docs/simulation.md``.
"""

from dataclasses import asdict, dataclass, field, fields, replace
import math
from pathlib import Path
from typing import Any, Mapping

from hip_reflex.param_spec import dotted_parameters
from sim_bridge.errors import InvalidSimInput

ACTUATOR_MODES = ('sea', 'ideal')
DEFAULT_JOINT_NAMES = ('left_hip', 'left_knee', 'right_hip', 'right_knee')


class SimConfigError(InvalidSimInput):
    """A simulation parameter is missing, unknown or out of range."""


def _check_positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) \
            or not math.isfinite(value) or value <= 0.0:
        raise SimConfigError(f'{name} must be a finite number > 0, got {value!r}')


def _check_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) \
            or not math.isfinite(value):
        raise SimConfigError(f'{name} must be a finite number, got {value!r}')


def _check_nonnegative(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) \
            or not math.isfinite(value) or value < 0.0:
        raise SimConfigError(f'{name} must be a finite number >= 0, got {value!r}')


#: |trunk pitch| [rad] beyond which the simulated biped counts as fallen (the
#: plant's default; evaluations of recorded ground truth use the same value).
FALL_PITCH_LIMIT = 1.4
#: Whole-robot CoM height [m] below which recorded ground truth counts as fallen.
FALL_COM_HEIGHT = 0.2


@dataclass(frozen=True)
class SeaParams:
    """
    One series elastic actuator (values reflected to the joint side).

    Motor side ``J_m q_m'' = u - tau_s`` with spring torque
    ``tau_s = k (q_m - q_j) + d (q_m' - q_j')``; inner torque loop
    ``u = tau_ref + kp (tau_ref - k delta) - kd k delta'`` (feedforward plus PD
    on the torque error measured from the spring deflection ``delta``),
    clipped to ``motor_torque_limit``; ``tau_ref`` is the command clipped to
    ``torque_limit``.

    Attributes
    ----------
    motor_inertia : float
        Reflected rotor inertia J_m [kg m^2].
    stiffness : float
        Spring stiffness k [N m/rad].
    damping : float
        Spring damping d [N m s/rad].
    kp : float
        Proportional gain of the torque loop [-].
    kd : float
        Derivative gain of the torque loop [s].
    motor_torque_limit : float
        Motor torque bound |u| [N m].
    torque_limit : float
        Joint torque command bound |tau_ref| [N m] (also the ideal-mode clip).

    """

    motor_inertia: float = 0.05  # [kg m^2]
    stiffness: float = 300.0  # [N m/rad]
    damping: float = 1.0  # [N m s/rad]
    kp: float = 9.0  # [-]
    kd: float = 0.054  # [s]
    motor_torque_limit: float = 20.0  # [N m]
    torque_limit: float = 10.0  # [N m]

    def __post_init__(self):
        """Validate every field."""
        for name in ('motor_inertia', 'stiffness', 'torque_limit', 'motor_torque_limit'):
            _check_positive(name, getattr(self, name))
        for name in ('damping', 'kp', 'kd'):
            _check_nonnegative(name, getattr(self, name))


def _default_knee() -> SeaParams:
    return SeaParams(motor_torque_limit=120.0, torque_limit=60.0)


@dataclass(frozen=True)
class SimConfig:
    """
    Robot, contact, actuator and fall-detection parameters.

    Attributes
    ----------
    trunk_mass : float
        [kg] (paper section 5: 20 kg).
    trunk_pitch_inertia : float
        Trunk inertia about its CoM and the pitch axis [kg m^2] (1.6).
    trunk_size : tuple of float
        Trunk collision box (x, y, z) [m], centred at the trunk frame = hip.
    trunk_com_offset_x, trunk_com_offset_z : float
        The trunk's CoM in the trunk frame, fore (+x) and up (+z) of the hip
        axis [m] (0: at the hip): an unmodelled payload's shift, within the
        trunk box (``|offset| <= size / 2``).
    thigh_length, shank_length : float
        [m] (0.25 each); the shank is measured from the knee to the foot
        sphere's centre.
    thigh_mass, shank_mass : float
        Per leg [kg] (0.45 + 0.45 = 0.9 kg per leg).
    thigh_com_fraction, shank_com_fraction : float
        Link CoM position from the proximal joint, as a fraction of length.
    leg_radius : float
        Radius of the leg rods (inertia and the thigh's collision capsule) [m].
    foot_radius : float
        Radius of the foot sphere [m].
    hip_half_width : float
        Lateral offset of each hip from the trunk centre (left at +y) [m].
    com_height : float
        Standing whole-robot CoM height above the ground z0 [m] (0.4).
    ground_friction : float
        Effective Coulomb friction coefficient foot-ground (0.8).
    gravity : float
        [m/s^2].
    time_step : float
        Physics step [s] (0.001).
    joint_names : tuple of str
        Joint names in command order (left hip, left knee, right hip, right knee).
    actuator_mode : str
        ``'sea'`` or ``'ideal'``.
    hip_actuator, knee_actuator : SeaParams
        Actuator parameters per joint type.
    fall_pitch_limit : float
        |trunk pitch| beyond this counts as fallen [rad].
    fall_airborne_time : float
        Both feet without contact for this long counts as fallen [s].

    """

    trunk_mass: float = 20.0  # [kg]
    trunk_pitch_inertia: float = 1.6  # [kg m^2]
    trunk_size: tuple = (0.16, 0.30, 0.30)  # [m]
    trunk_com_offset_x: float = 0.0  # [m]
    trunk_com_offset_z: float = 0.0  # [m]
    thigh_length: float = 0.25  # [m]
    shank_length: float = 0.25  # [m]
    thigh_mass: float = 0.45  # [kg]
    shank_mass: float = 0.45  # [kg]
    thigh_com_fraction: float = 0.5  # [-]
    shank_com_fraction: float = 0.5  # [-]
    leg_radius: float = 0.02  # [m]
    foot_radius: float = 0.02  # [m]
    hip_half_width: float = 0.1  # [m]
    com_height: float = 0.4  # [m]
    ground_friction: float = 0.8  # [-]
    gravity: float = 9.81  # [m/s^2]
    time_step: float = 0.001  # [s]
    joint_names: tuple = DEFAULT_JOINT_NAMES
    actuator_mode: str = 'sea'
    hip_actuator: SeaParams = field(default_factory=SeaParams)
    knee_actuator: SeaParams = field(default_factory=_default_knee)
    fall_pitch_limit: float = FALL_PITCH_LIMIT  # [rad]
    fall_airborne_time: float = 0.1  # [s]

    def __post_init__(self):
        """Validate every field; raise SimConfigError naming the bad one."""
        for name in ('trunk_mass', 'trunk_pitch_inertia', 'thigh_length', 'shank_length',
                     'thigh_mass', 'shank_mass', 'leg_radius', 'foot_radius',
                     'hip_half_width', 'com_height', 'ground_friction', 'gravity',
                     'time_step', 'fall_pitch_limit', 'fall_airborne_time'):
            _check_positive(name, getattr(self, name))
        for name in ('thigh_com_fraction', 'shank_com_fraction'):
            value = getattr(self, name)
            _check_nonnegative(name, value)
            if value > 1.0:
                raise SimConfigError(f'{name} must be in [0, 1], got {value!r}')
        size = tuple(self.trunk_size)
        if len(size) != 3:
            raise SimConfigError(f'trunk_size must have 3 entries (x, y, z), got {size!r}')
        for value in size:
            _check_positive('trunk_size', value)
        object.__setattr__(self, 'trunk_size', tuple(float(v) for v in size))
        for name, extent in (('trunk_com_offset_x', size[0]), ('trunk_com_offset_z', size[2])):
            value = getattr(self, name)
            _check_finite(name, value)
            if abs(value) > 0.5 * extent:
                raise SimConfigError(f'{name} must be within the trunk box, |{name}| <= '
                                     f'{0.5 * extent!r} m, got {value!r}')
        names = tuple(self.joint_names)
        if len(names) != 4 or len(set(names)) != 4 \
                or not all(isinstance(n, str) and n for n in names):
            raise SimConfigError(
                f'joint_names must be 4 distinct non-empty strings, got {names!r}')
        object.__setattr__(self, 'joint_names', names)
        if self.actuator_mode not in ACTUATOR_MODES:
            raise SimConfigError(
                f'actuator_mode must be one of {ACTUATOR_MODES}, got {self.actuator_mode!r}')
        for name in ('hip_actuator', 'knee_actuator'):
            if not isinstance(getattr(self, name), SeaParams):
                raise SimConfigError(f'{name} must be a SeaParams, got {getattr(self, name)!r}')
        if self.fall_pitch_limit >= math.pi:
            raise SimConfigError(
                f'fall_pitch_limit must be < pi, got {self.fall_pitch_limit!r}')
        leg = self.thigh_length + self.shank_length
        if not self.com_height < leg + self.foot_radius:
            raise SimConfigError(
                f'com_height {self.com_height!r} must be below the stretched leg '
                f'{leg + self.foot_radius!r} m')
        if self.time_step > 0.01:
            raise SimConfigError(f'time_step must be <= 0.01 s, got {self.time_step!r}')

    # ------------------------------------------------------------------ derived
    @property
    def leg_mass(self) -> float:
        """Mass of one leg [kg]."""
        return self.thigh_mass + self.shank_mass

    @property
    def total_mass(self) -> float:
        """Whole-robot mass m [kg] (trunk and both legs)."""
        return self.trunk_mass + 2.0 * self.leg_mass

    @property
    def hip_torque_limit_total(self) -> float:
        """Total hip torque bound tau_max [N m] (both hips)."""
        return 2.0 * self.hip_actuator.torque_limit

    def with_changes(self, **changes: Any) -> 'SimConfig':
        """Return a copy with some fields replaced (validated)."""
        return replace(self, **changes)

    # ---------------------------------------------------------------- loading
    def to_dict(self) -> dict:
        """Nested ``{'robot': ..., 'actuators': ...}`` dict (the YAML layout)."""
        robot = {}
        for f in fields(self):
            if f.name in ('actuator_mode', 'hip_actuator', 'knee_actuator'):
                continue
            value = getattr(self, f.name)
            robot[f.name] = list(value) if isinstance(value, tuple) else value
        return {'robot': robot,
                'actuators': {'mode': self.actuator_mode,
                              'hip': asdict(self.hip_actuator),
                              'knee': asdict(self.knee_actuator)}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> 'SimConfig':
        """
        Build from the ``ros__parameters`` content of ``config/sim.yaml``.

        Accepts nested keys (``{'robot': {'trunk_mass': 20.0}}``) or ROS-style
        dotted keys (``{'robot.trunk_mass': 20.0}``). Only ``robot.*`` and
        ``actuators.*`` are read; other keys (the node's parameters) are ignored.
        Unknown keys under ``robot`` or ``actuators`` raise SimConfigError.
        """
        if not isinstance(data, Mapping):
            raise SimConfigError(f'config data must be a mapping, got {type(data).__name__}')
        flat = dotted_parameters(data)
        robot_fields = {f.name for f in fields(cls)} - {
            'actuator_mode', 'hip_actuator', 'knee_actuator'}
        sea_fields = {f.name for f in fields(SeaParams)}
        kwargs: dict = {}
        sea_kwargs: dict = {'hip': {}, 'knee': {}}
        for key, value in flat.items():
            parts = key.split('.')
            if parts[0] == 'robot':
                if len(parts) != 2 or parts[1] not in robot_fields:
                    raise SimConfigError(f'unknown simulation parameter {key!r}')
                kwargs[parts[1]] = tuple(value) if isinstance(value, list) else value
            elif parts[0] == 'actuators':
                if parts[1:] == ['mode']:
                    kwargs['actuator_mode'] = value
                elif len(parts) == 3 and parts[1] in sea_kwargs and parts[2] in sea_fields:
                    sea_kwargs[parts[1]][parts[2]] = value
                else:
                    raise SimConfigError(f'unknown simulation parameter {key!r}')
        kwargs['hip_actuator'] = SeaParams(**sea_kwargs['hip'])
        if sea_kwargs['knee']:
            knee = asdict(_default_knee())
            knee.update(sea_kwargs['knee'])
            kwargs['knee_actuator'] = SeaParams(**knee)
        return cls(**kwargs)

    @classmethod
    def from_yaml(cls, path) -> 'SimConfig':
        """
        Load ``sim_bridge: ros__parameters: {robot: ..., actuators: ...}``.

        The section may be keyed for any namespace (``/**/sim_bridge:``, as
        ``config/sim.yaml`` is, or ``/robot1/sim_bridge:``): the first key whose
        last name is ``sim_bridge``.
        """
        import yaml
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise SimConfigError(f'cannot read config file {str(path)!r}: {exc}') from exc
        data = yaml.safe_load(text) or {}
        try:
            key = next(k for k in data if str(k).rstrip('/').split('/')[-1] == 'sim_bridge')
            params = data[key]['ros__parameters']
        except (StopIteration, KeyError, TypeError) as exc:
            raise SimConfigError(
                f'{str(path)!r} has no sim_bridge: ros__parameters: section') from exc
        return cls.from_dict(params)
