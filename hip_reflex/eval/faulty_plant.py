"""
The faulty robot of the Monte Carlo: :class:`FaultySensors` and :class:`FaultyPlant`.

:class:`FaultyPlant` wraps a :class:`sim_bridge.plant.BipedPlant` built from
the draw's model error (:func:`hip_reflex.eval.faults.simulated_config`) with
the sensor faults of :class:`FaultySensors`, so the unchanged no-ROS episode
runner :func:`hip_reflex.eval.evaluation.run_episode` plays the faulty robot
(pass it as ``plant=``).  What a dropped or delayed sample means for the
controller is described in :mod:`hip_reflex.eval.faults`.
"""

from collections import deque
from dataclasses import replace
import math
from typing import Optional

from hip_reflex.eval.faults import check_rng, draw_faults, FaultConfig, FaultDraw, simulated_config
import numpy as np

__all__ = ['FaultyPlant', 'FaultySensors']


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
        check_rng(rng)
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
        check_rng(rng)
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
