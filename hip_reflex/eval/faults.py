"""
The faults of the robustness Monte Carlo (docs/robustness.md) and their draw, ROS-free.

Two kinds of faults, both drawn from a seeded :class:`numpy.random.Generator`
(:func:`draw_faults`; the faulty robot that plays them is
:mod:`hip_reflex.eval.faulty_plant`):

* **Sensor faults** (:class:`FaultySensors`): IMU noise and bias (pitch of
  the orientation quaternion and the gyro), joint encoder noise (position and
  velocity), dropped joint and IMU samples (independently, Bernoulli per
  tick) and a constant sensing delay (a delay line of whole ticks).
* **Model error** of the *simulated* robot (:func:`simulated_config`): the
  robot's mass, trunk inertia and CoM height off by up to +-20 %, and the SEA
  spring stiffness off by up to +-30 %, applied with
  :meth:`sim_bridge.config.SimConfig.with_changes` while the controller keeps
  its nominal model; and an unmodelled **payload** (off unless set, e.g.
  :data:`PAYLOAD_FAULTS`): the trunk mass -20 % to +30 % and the trunk CoM up
  to 3 cm fore or aft and 5 cm up of the hip (``SimConfig.trunk_com_offset_x``,
  ``_z``).

:class:`hip_reflex.eval.faulty_plant.FaultyPlant` wraps a
:class:`sim_bridge.plant.BipedPlant` with both,
so the unchanged no-ROS episode runner :func:`hip_reflex.eval.evaluation.run_episode`
plays the faulty robot (pass it as ``plant=``).  What a fault means for the
controller follows the reflex node's semantics (docs/nodes.md):

* a dropped *joint* sample is a tick that does not happen: the robot keeps
  applying the last command (an effort controller holds its last command).
  The runner still ticks, so the wrapper hands it the previous delivered
  sample again (same stamp: the estimator accepts it and nothing changes) and
  applies the previous command instead of the new one;
* a dropped *IMU* sample: the tick uses the latest IMU sample delivered
  before it (zero-order hold, the node's ``unpaired_imu`` path);
* a delay of ``d`` ticks: the sample stamped ``t`` is delivered at ``t + d dt``
  and ticks the controller then.  The episode's stamps are therefore ``d dt``
  behind the plant (add :attr:`FaultyPlant.delay` to a recovery time measured
  on the stamps); the ground truth is always the current one.  Before the
  push (``t = 0``) the delay line holds the robot at rest, so the push is seen
  ``d`` ticks late.

CoM height error: the standing CoM height is set by the controller's knee
height hold on its *estimated* height, so changing ``SimConfig.com_height``
alone would only start the robot elsewhere.  The true CoM height is made
``z0 (1 + e)`` by scaling both leg links by ``s = (z0 (1 + e) - r) / (z0 - r)``
(``r`` the foot radius, unchanged): with all masses scaled alike the
whole-robot CoM chain scales by ``s``, so at the joint angles where the
nominal estimator reads ``z0`` the true height is ``s (z0 - r) + r``
(docs/estimation.md), and the simulated robot is reset there.  The
estimator's ``x`` is then ``1/s`` of the truth (a gain error as well).
"""

from dataclasses import dataclass, replace
import math
from typing import Optional, Tuple

from hip_reflex.errors import InvalidInput
from hip_reflex.model.robot_model import RobotModel
import numpy as np

__all__ = ['FaultConfig', 'FaultDraw', 'NO_FAULTS', 'PAYLOAD_FAULTS', 'check_rng',
           'draw_faults', 'simulated_config']


class FaultConfigError(InvalidInput):
    """A fault setting is out of range."""


def _nonnegative(name, value, upper=None):
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or value < 0.0 or (upper is not None and value > upper)):
        bound = '' if upper is None else f' and <= {upper}'
        raise FaultConfigError(f'FaultConfig.{name} must be finite, >= 0{bound}, got {value!r}')


@dataclass(frozen=True)
class FaultConfig:
    """
    Fault levels (standard deviations, uniform half-ranges, probabilities).

    Attributes
    ----------
    pitch_noise : float
        White noise on the IMU pitch (a rotation of the quaternion about the
        trunk y axis) [rad].
    pitch_bias : float
        Half-range of the per-episode constant pitch bias, uniform [rad].
    gyro_noise : float
        White noise on each gyro axis [rad/s].
    gyro_bias : float
        Half-range of the per-episode constant gyro bias on each axis [rad/s].
    accel_noise : float
        White noise on each accelerometer axis [m/s^2] (checked, not used).
    joint_position_noise : float
        Encoder noise on each joint angle [rad].
    joint_velocity_noise : float
        Noise on each joint rate [rad/s].
    drop_probability : float
        Probability that a joint sample, and independently an IMU sample, is lost.
    delay_ticks : tuple of 2 int
        Inclusive range of the per-episode sensing delay in control ticks
        (1 ms each), uniform.
    mass_error : float
        Half-range of the relative error of the simulated robot's mass (trunk
        and links alike), uniform [-].
    inertia_error : float
        Half-range of the relative error of the simulated trunk inertia [-].
    com_height_error : float
        Half-range of the relative error of the true standing CoM height [-].
    stiffness_error : float
        Half-range of the relative error of the SEA spring stiffness, drawn
        separately for the hips and the knees [-].
    payload_mass : tuple of 2 float
        Range ``(lo, hi)`` of the payload's relative change of the trunk mass,
        uniform, ``-0.5 <= lo <= hi <= 1`` [-] (on top of ``mass_error``).
    payload_com_x : float
        Half-range of the trunk CoM's fore/aft offset from the hip, uniform [m],
        at most 0.08 (the trunk box).
    payload_com_z : tuple of 2 float
        Range ``(lo, hi)`` of the trunk CoM's offset up from the hip, uniform,
        ``-0.15 <= lo <= hi <= 0.15`` [m].

    A config without a payload (all three zero) draws exactly the random
    numbers it drew before the payload existed (same episodes per seed).

    """

    pitch_noise: float = 0.001  # [rad]
    pitch_bias: float = 0.0002  # [rad]
    gyro_noise: float = 0.01  # [rad/s]
    gyro_bias: float = 0.0005  # [rad/s]
    accel_noise: float = 0.05  # [m/s^2]
    joint_position_noise: float = 5e-4  # [rad]
    joint_velocity_noise: float = 0.01  # [rad/s]
    drop_probability: float = 0.1  # [-]
    delay_ticks: Tuple[int, int] = (1, 5)  # [ticks]
    mass_error: float = 0.2  # [-]
    inertia_error: float = 0.2  # [-]
    com_height_error: float = 0.2  # [-]
    stiffness_error: float = 0.3  # [-]
    payload_mass: Tuple[float, float] = (0.0, 0.0)  # [-]
    payload_com_x: float = 0.0  # [m]
    payload_com_z: Tuple[float, float] = (0.0, 0.0)  # [m]

    def __post_init__(self):
        """Validate every field (FaultConfigError names the bad one)."""
        for name in ('pitch_noise', 'pitch_bias', 'gyro_noise', 'gyro_bias', 'accel_noise',
                     'joint_position_noise', 'joint_velocity_noise'):
            _nonnegative(name, getattr(self, name))
        _nonnegative('drop_probability', self.drop_probability, 0.9)
        for name in ('mass_error', 'inertia_error', 'com_height_error', 'stiffness_error'):
            _nonnegative(name, getattr(self, name), 0.5)
        ticks = tuple(self.delay_ticks)
        if (len(ticks) != 2 or not all(isinstance(t, int) and not isinstance(t, bool)
                                       for t in ticks) or not 0 <= ticks[0] <= ticks[1] <= 100):
            raise FaultConfigError(
                f'FaultConfig.delay_ticks must be two ints 0 <= lo <= hi <= 100, got {ticks!r}')
        object.__setattr__(self, 'delay_ticks', ticks)
        _nonnegative('payload_com_x', self.payload_com_x, 0.08)
        for name, low, high in (('payload_mass', -0.5, 1.0), ('payload_com_z', -0.15, 0.15)):
            value = getattr(self, name)
            try:
                lo, hi = (float(v) for v in value)
            except (TypeError, ValueError):
                raise FaultConfigError(f'FaultConfig.{name} must be two numbers (lo, hi), '
                                       f'got {value!r}') from None
            if not low <= lo <= hi <= high:  # also rejects nan
                raise FaultConfigError(f'FaultConfig.{name} must be {low} <= lo <= hi <= '
                                       f'{high}, got {value!r}')
            object.__setattr__(self, name, (lo, hi))

    @property
    def has_payload(self) -> bool:
        """Return whether a payload is drawn (any of its ranges non-zero)."""
        return (self.payload_mass != (0.0, 0.0) or self.payload_com_x != 0.0
                or self.payload_com_z != (0.0, 0.0))


#: No faults at all (every level zero): the wrapper then passes the plant through.
NO_FAULTS = FaultConfig(pitch_noise=0.0, pitch_bias=0.0, gyro_noise=0.0, gyro_bias=0.0,
                        accel_noise=0.0, joint_position_noise=0.0, joint_velocity_noise=0.0,
                        drop_probability=0.0, delay_ticks=(0, 0), mass_error=0.0,
                        inertia_error=0.0, com_height_error=0.0, stiffness_error=0.0)

#: The default faults plus the unmodelled payload of the recovery-quality
#: requirement: trunk mass -20 % to +30 %, its CoM +-3 cm fore/aft, 0 to 5 cm up.
PAYLOAD_FAULTS = FaultConfig(payload_mass=(-0.2, 0.3), payload_com_x=0.03,
                             payload_com_z=(0.0, 0.05))


@dataclass(frozen=True)
class FaultDraw:
    """
    The per-episode constants of one fault realisation.

    Attributes
    ----------
    pitch_bias : float
        IMU pitch bias [rad].
    gyro_bias : tuple of 3 float
        Gyro bias (trunk frame) [rad/s].
    delay_ticks : int
        Sensing delay [ticks].
    mass_scale, inertia_scale, com_height_scale : float
        True / nominal robot mass, trunk inertia, standing CoM height.
    hip_stiffness_scale, knee_stiffness_scale : float
        True / nominal SEA spring stiffness.
    trunk_mass_scale : float
        The payload: true / nominal trunk mass, on top of ``mass_scale``.
    trunk_com_x, trunk_com_z : float
        The payload: the trunk CoM fore of and above the hip [m].

    """

    pitch_bias: float = 0.0
    gyro_bias: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    delay_ticks: int = 0
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    com_height_scale: float = 1.0
    hip_stiffness_scale: float = 1.0
    knee_stiffness_scale: float = 1.0
    trunk_mass_scale: float = 1.0
    trunk_com_x: float = 0.0  # [m]
    trunk_com_z: float = 0.0  # [m]

    def as_dict(self) -> dict:
        """Return the draw as a plain dict (for reports)."""
        return {'pitch_bias': self.pitch_bias, 'gyro_bias': list(self.gyro_bias),
                'delay_ticks': self.delay_ticks, 'mass_scale': self.mass_scale,
                'inertia_scale': self.inertia_scale, 'com_height_scale': self.com_height_scale,
                'hip_stiffness_scale': self.hip_stiffness_scale,
                'knee_stiffness_scale': self.knee_stiffness_scale,
                'trunk_mass_scale': self.trunk_mass_scale, 'trunk_com_x': self.trunk_com_x,
                'trunk_com_z': self.trunk_com_z}


def check_rng(rng):
    """Raise ValueError unless ``rng`` is a :class:`numpy.random.Generator`."""
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f'rng must be a numpy.random.Generator, got {rng!r}')


def draw_faults(config: FaultConfig, rng: np.random.Generator) -> FaultDraw:
    """
    Draw the per-episode constants of ``config`` (uniform within the half-ranges).

    Raises
    ------
    ValueError
        If ``config`` is not a :class:`FaultConfig` or ``rng`` not a Generator.

    """
    if not isinstance(config, FaultConfig):
        raise ValueError(f'config must be a FaultConfig, got {config!r}')
    check_rng(rng)

    def scale(half):
        return float(1.0 + rng.uniform(-half, half))

    lo, hi = config.delay_ticks
    draw = FaultDraw(
        pitch_bias=float(rng.uniform(-config.pitch_bias, config.pitch_bias)),
        gyro_bias=tuple(float(v) for v in rng.uniform(-config.gyro_bias, config.gyro_bias, 3)),
        delay_ticks=int(rng.integers(lo, hi + 1)),
        mass_scale=scale(config.mass_error), inertia_scale=scale(config.inertia_error),
        com_height_scale=scale(config.com_height_error),
        hip_stiffness_scale=scale(config.stiffness_error),
        knee_stiffness_scale=scale(config.stiffness_error))
    if not config.has_payload:  # drawn last: a config without one draws as before
        return draw
    return replace(draw, trunk_mass_scale=float(1.0 + rng.uniform(*config.payload_mass)),
                   trunk_com_x=float(rng.uniform(-config.payload_com_x, config.payload_com_x)),
                   trunk_com_z=float(rng.uniform(*config.payload_com_z)))


def simulated_config(draw: FaultDraw, base=None, model: Optional[RobotModel] = None):
    """
    Return the ``SimConfig`` of the simulated robot with the draw's model error.

    Masses (trunk, thighs, shanks) times ``mass_scale``, trunk inertia times
    ``inertia_scale``, both leg links times ``s = (z0 c - r) / (z0 - r)`` and the
    standing CoM height ``z0 c`` (``c = com_height_scale``, ``z0`` and ``r``
    from ``model``; see the module docstring), SEA stiffness times the hip and
    knee scales, the trunk mass also times ``trunk_mass_scale`` and its CoM
    offset ``(trunk_com_x, trunk_com_z)`` (the payload).  The controller keeps
    ``model``.

    Parameters
    ----------
    draw : FaultDraw
        The model-error factors.
    base : SimConfig, optional
        Nominal simulation (default ``SimConfig()``).
    model : RobotModel, optional
        The controller's model (default ``RobotModel()``).

    """
    from sim_bridge.config import SimConfig
    base = SimConfig() if base is None else base
    model = RobotModel() if model is None else model
    if not isinstance(draw, FaultDraw):
        raise ValueError(f'draw must be a FaultDraw, got {draw!r}')
    z0, r = model.com_height, model.foot_radius
    height = z0 * draw.com_height_scale
    s = (height - r) / (z0 - r)
    m = draw.mass_scale
    return base.with_changes(
        trunk_mass=base.trunk_mass * m * draw.trunk_mass_scale,
        trunk_com_offset_x=draw.trunk_com_x, trunk_com_offset_z=draw.trunk_com_z,
        thigh_mass=base.thigh_mass * m,
        shank_mass=base.shank_mass * m,
        trunk_pitch_inertia=base.trunk_pitch_inertia * draw.inertia_scale,
        thigh_length=base.thigh_length * s, shank_length=base.shank_length * s,
        com_height=height,
        hip_actuator=replace(base.hip_actuator,
                             stiffness=base.hip_actuator.stiffness * draw.hip_stiffness_scale),
        knee_actuator=replace(base.knee_actuator,
                              stiffness=base.knee_actuator.stiffness
                              * draw.knee_stiffness_scale))
