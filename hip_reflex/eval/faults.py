"""
Fault injection for the robustness Monte Carlo (docs/robustness.md), ROS-free.

Two kinds of faults, both drawn from a seeded :class:`numpy.random.Generator`:

* **Sensor faults** (:class:`FaultySensors`): IMU noise and bias (pitch of
  the orientation quaternion and the gyro), joint encoder noise (position and
  velocity), dropped joint and IMU samples (independently, Bernoulli per
  tick) and a constant sensing delay (a delay line of whole ticks).
* **Model error** of the *simulated* robot (:func:`simulated_config`): the
  robot's mass, trunk inertia and CoM height off by up to +-20 %, and the SEA
  spring stiffness off by up to +-30 %, applied with
  :meth:`sim_bridge.config.SimConfig.with_changes` while the controller keeps
  its nominal model.

:class:`FaultyPlant` wraps a :class:`sim_bridge.plant.BipedPlant` with both,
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

from collections import deque
from dataclasses import dataclass, replace
import math
from typing import Optional, Tuple

from hip_reflex.errors import InvalidInput
from hip_reflex.model.robot_model import RobotModel
import numpy as np

__all__ = ['FaultConfig', 'FaultDraw', 'FaultyPlant', 'FaultySensors', 'NO_FAULTS',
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


#: No faults at all (every level zero): the wrapper then passes the plant through.
NO_FAULTS = FaultConfig(pitch_noise=0.0, pitch_bias=0.0, gyro_noise=0.0, gyro_bias=0.0,
                        accel_noise=0.0, joint_position_noise=0.0, joint_velocity_noise=0.0,
                        drop_probability=0.0, delay_ticks=(0, 0), mass_error=0.0,
                        inertia_error=0.0, com_height_error=0.0, stiffness_error=0.0)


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

    """

    pitch_bias: float = 0.0
    gyro_bias: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    delay_ticks: int = 0
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    com_height_scale: float = 1.0
    hip_stiffness_scale: float = 1.0
    knee_stiffness_scale: float = 1.0

    def as_dict(self) -> dict:
        """Return the draw as a plain dict (for reports)."""
        return {'pitch_bias': self.pitch_bias, 'gyro_bias': list(self.gyro_bias),
                'delay_ticks': self.delay_ticks, 'mass_scale': self.mass_scale,
                'inertia_scale': self.inertia_scale, 'com_height_scale': self.com_height_scale,
                'hip_stiffness_scale': self.hip_stiffness_scale,
                'knee_stiffness_scale': self.knee_stiffness_scale}


def _check_rng(rng):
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
    _check_rng(rng)

    def scale(half):
        return float(1.0 + rng.uniform(-half, half))

    lo, hi = config.delay_ticks
    return FaultDraw(
        pitch_bias=float(rng.uniform(-config.pitch_bias, config.pitch_bias)),
        gyro_bias=tuple(float(v) for v in rng.uniform(-config.gyro_bias, config.gyro_bias, 3)),
        delay_ticks=int(rng.integers(lo, hi + 1)),
        mass_scale=scale(config.mass_error), inertia_scale=scale(config.inertia_error),
        com_height_scale=scale(config.com_height_error),
        hip_stiffness_scale=scale(config.stiffness_error),
        knee_stiffness_scale=scale(config.stiffness_error))


def simulated_config(draw: FaultDraw, base=None, model: Optional[RobotModel] = None):
    """
    Return the ``SimConfig`` of the simulated robot with the draw's model error.

    Masses (trunk, thighs, shanks) times ``mass_scale``, trunk inertia times
    ``inertia_scale``, both leg links times ``s = (z0 c - r) / (z0 - r)`` and the
    standing CoM height ``z0 c`` (``c = com_height_scale``, ``z0`` and ``r``
    from ``model``; see the module docstring), SEA stiffness times the hip and
    knee scales.  The controller keeps ``model``.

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
        trunk_mass=base.trunk_mass * m, thigh_mass=base.thigh_mass * m,
        shank_mass=base.shank_mass * m,
        trunk_pitch_inertia=base.trunk_pitch_inertia * draw.inertia_scale,
        thigh_length=base.thigh_length * s, shank_length=base.shank_length * s,
        com_height=height,
        hip_actuator=replace(base.hip_actuator,
                             stiffness=base.hip_actuator.stiffness * draw.hip_stiffness_scale),
        knee_actuator=replace(base.knee_actuator,
                              stiffness=base.knee_actuator.stiffness
                              * draw.knee_stiffness_scale))


def _pitch_rotate(quat_xyzw, angle):
    """Return ``q * q_y(angle)``: the trunk orientation turned by ``angle`` about its y axis."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    c, s = math.cos(0.5 * angle), math.sin(0.5 * angle)
    # Hamilton product (w, x, y, z) * (c, 0, s, 0).
    return np.array([x * c - z * s, y * c + w * s, z * c + x * s, w * c - y * s])


class FaultySensors:
    """
    Noise, bias, drops and delay on a stream of plant observations.

    Parameters
    ----------
    config : FaultConfig
        Noise levels and the drop probability.
    draw : FaultDraw
        Biases and the delay of this episode.
    rng : numpy.random.Generator
        Source of the per-tick noise and drops.

    """

    def __init__(self, config: FaultConfig, draw: FaultDraw, rng: np.random.Generator):
        if not isinstance(config, FaultConfig):
            raise ValueError(f'config must be a FaultConfig, got {config!r}')
        if not isinstance(draw, FaultDraw):
            raise ValueError(f'draw must be a FaultDraw, got {draw!r}')
        _check_rng(rng)
        self._cfg = config
        self._draw = draw
        self._rng = rng
        self._line = deque()
        self._delivered = None
        self.dropped_joints = 0
        self.dropped_imu = 0

    def corrupt(self, obs):
        """Return ``obs`` with noise and biases on its joint and IMU readings."""
        cfg, draw, rng = self._cfg, self._draw, self._rng
        j, imu = obs.joints, obs.imu
        n = len(j.position)
        joints = replace(j, position=j.position + rng.normal(0.0, 1.0, n)
                         * cfg.joint_position_noise,
                         velocity=j.velocity + rng.normal(0.0, 1.0, n) * cfg.joint_velocity_noise)
        pitch_error = draw.pitch_bias + cfg.pitch_noise * rng.normal()
        gyro = (imu.angular_velocity_body + np.asarray(draw.gyro_bias)
                + rng.normal(0.0, 1.0, 3) * cfg.gyro_noise)
        imu = replace(imu, orientation_xyzw=_pitch_rotate(imu.orientation_xyzw, pitch_error),
                      angular_velocity_body=gyro,
                      linear_acceleration_body=imu.linear_acceleration_body
                      + rng.normal(0.0, 1.0, 3) * cfg.accel_noise)
        return replace(obs, joints=joints, imu=imu)

    def start(self, rest_obs, dt):
        """
        Begin an episode: fill the delay line with the rest state before ``t = 0``.

        ``rest_obs`` is the robot at rest; its readings are stamped
        ``-d dt, ..., -dt`` (the time before the push).
        """
        self._line.clear()
        self._delivered = None
        d = self._draw.delay_ticks
        for i in range(d):
            self._line.append(self.corrupt(replace(rest_obs, time=(i - d) * dt)))

    def deliver(self, obs):
        """
        Push the true ``obs`` into the delay line and return what the controller gets.

        Returns
        -------
        (Observation, bool)
            The delivered observation (the current ground truth, the delayed,
            possibly held readings and their stamp) and whether the joint
            sample was dropped (no tick: the caller keeps the last command).

        """
        self._line.append(self.corrupt(obs))
        sample = self._line.popleft()
        previous = self._delivered
        dropped = False
        if previous is not None:
            p = self._cfg.drop_probability
            if p > 0.0 and self._rng.random() < p:
                sample, dropped = previous, True
                self.dropped_joints += 1
            elif p > 0.0 and self._rng.random() < p:
                sample = replace(sample, imu=previous.imu)
                self.dropped_imu += 1
        self._delivered = sample
        return replace(sample, truth=obs.truth), dropped


class FaultyPlant:
    """
    A :class:`sim_bridge.plant.BipedPlant` with model error and faulty sensors.

    Implements what :func:`hip_reflex.eval.evaluation.run_episode` uses of a plant
    (``reset``, ``step``, ``observe``, ``apply_impulse``, ``time_step``,
    ``standing_efforts``, ``close``).

    Parameters
    ----------
    config : FaultConfig
        Fault levels.
    rng : numpy.random.Generator
        Seeded source of every random number of the episode.
    draw : FaultDraw, optional
        Use this realisation instead of drawing one from ``rng``.
    base : SimConfig, optional
        Nominal simulation.
    model : RobotModel, optional
        The controller's model (for the CoM height error).

    """

    def __init__(self, config: FaultConfig, rng: np.random.Generator,
                 draw: Optional[FaultDraw] = None, base=None, model=None):
        from sim_bridge.plant import BipedPlant
        _check_rng(rng)
        self.draw = draw_faults(config, rng) if draw is None else draw
        self.sim_config = simulated_config(self.draw, base, model)
        self.plant = BipedPlant(self.sim_config)
        self.sensors = FaultySensors(config, self.draw, rng)
        self.time_step = self.plant.time_step
        self._last_efforts = None
        self._obs = None

    @property
    def delay(self) -> float:
        """Sensing delay [s]: the episode's stamps lag the plant by this much."""
        return self.draw.delay_ticks * self.time_step

    @property
    def standing_efforts(self):
        """Return the static joint torques of the reset posture [N m]."""
        return self.plant.standing_efforts

    def reset(self, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0):
        """Reset to rest, start the delay line there, then apply the perturbation."""
        rest = self.plant.reset()
        self.sensors.start(rest, self.time_step)
        obs = self.plant.reset(x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot)
        self._last_efforts = self.plant.standing_efforts
        self._obs, self._hold = self.sensors.deliver(obs)
        return self._obs

    def step(self, joint_efforts):
        """Step with ``joint_efforts``, or with the last ones if this tick's sample was lost."""
        efforts = self._last_efforts if self._hold else joint_efforts
        self._last_efforts = efforts
        obs = self.plant.step(efforts)
        self._obs, self._hold = self.sensors.deliver(obs)
        return self._obs

    def observe(self):
        """Return the last delivered observation with the current ground truth."""
        return replace(self._obs, truth=self.plant.observe().truth)

    def apply_impulse(self, delta_x_dot=0.0, delta_theta_dot=0.0):
        """Apply an impulse to the simulated robot (seen by the sensors after the delay)."""
        self.plant.apply_impulse(delta_x_dot=delta_x_dot, delta_theta_dot=delta_theta_dot)

    def close(self):
        """Close the simulated robot."""
        self.plant.close()

    def __enter__(self):
        """Enter a ``with`` block."""
        return self

    def __exit__(self, *exc):
        """Close on leaving a ``with`` block."""
        self.close()
