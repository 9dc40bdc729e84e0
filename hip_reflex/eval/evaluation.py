"""
Closed-loop episodes without ROS: plant + estimator + detector + commander.

:func:`run_episode` resets the simulated SEA biped (:class:`sim_bridge.plant.BipedPlant`)
to a scenario's perturbed state (the push at ``t = 0``), optionally applies a
second push, and runs the controller at 1 kHz exactly as the reflex node does
(estimator from noisy joint and IMU readings, push detector, one commander
tick per physics step).  It returns the time series and the recovery metrics
of :mod:`hip_reflex.eval.recovery` on the ground truth: recovered when ``|S| < 0.01 m/s``,
``|theta| < 0.01 rad`` and ``|theta_dot| < 0.05 rad/s`` from then on;
recovery time from the push to that moment.

PyBullet is imported lazily (through :mod:`sim_bridge.plant`).

"""

from dataclasses import dataclass, field
import math
from typing import Optional, Tuple

from hip_reflex.control.commander import Commander, CommanderConfig
from hip_reflex.control.control_defaults import (IDENTIFIED, MU, THETA_MAX, TORQUE_HEADROOM,
                                                 tuned_gain, TUNED_Q, TUNED_R)
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.estimation.detector import DetectorConfig, PushDetector
from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
from hip_reflex.eval.episode import Push
from hip_reflex.eval.recovery import HOLD, RECOVERY, settled_since
from hip_reflex.eval.scenarios import SCENARIOS
from hip_reflex.model.robot_model import RobotModel
import numpy as np

__all__ = ['EpisodeResult', 'PAPER_SCENARIOS', 'Push', 'RECOVERY', 'SensorNoise',
           'controller_config', 'recovery_time', 'run_episode']


#: The paper's section 5 pushes (the state right after the push), from the demo's scenarios.
PAPER_SCENARIOS = {key: scenario.push for key, scenario in SCENARIOS.items()}


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian noise on the readings (standard deviations; zero: off)."""

    joint_position: float = 2e-4  # [rad]
    joint_velocity: float = 5e-3  # [rad/s]
    gyro: float = 5e-3  # [rad/s]


@dataclass
class EpisodeResult:
    """
    Time series and metrics of one episode.

    Arrays are per tick: ``time`` [s], ``truth`` (n, 4) ground truth
    ``(x, x_dot, theta, theta_dot)`` with ``x`` relative to the foot centre,
    ``estimate`` (n, 4), ``tau`` commanded hip torque [N m], ``modes`` (str;
    empty and ``estimate`` unset without ``record``).  ``events``: detector
    events; ``fallen``: the plant's fall flag; ``recovery_time`` [s] or None
    (:func:`recovery_time`); ``peak_pitch`` max ``|theta|`` [rad];
    ``mode_switches``: commander mode changes; ``info``: free-form extras
    (``'primitives'``: the ``(start stamp, Primitive)`` of each plan followed).
    """

    time: np.ndarray
    truth: np.ndarray
    estimate: np.ndarray
    tau: np.ndarray
    modes: list
    events: int
    fallen: bool
    recovery_time: Optional[float]
    peak_pitch: float
    mode_switches: int = 0
    info: dict = field(default_factory=dict)

    @property
    def recovered(self) -> bool:
        """Return whether the episode ended recovered and standing."""
        return self.recovery_time is not None


def recovery_time(time, truth, omega, *, hold=HOLD, thresholds=RECOVERY):
    """
    Return the first time from which the recovery test holds until the end.

    The test of :mod:`hip_reflex.eval.recovery` on ``S = omega x + x_dot``.

    Parameters
    ----------
    time : array (n,)
        Times [s].
    truth : array (n, 4)
        ``(x, x_dot, theta, theta_dot)``.
    omega : float
        ``omega`` [1/s] of ``S = omega x + x_dot``.
    hold : float
        The test must have held for at least this long at the end [s]
        (otherwise the episode was too short to tell): None returned.
    thresholds : tuple of 3 float
        ``|S|`` [m/s], ``|theta|`` [rad], ``|theta_dot|`` [rad/s] (default :data:`RECOVERY`).

    Returns
    -------
    float or None

    """
    truth = np.asarray(truth, dtype=float).reshape(-1, 4)
    return settled_since(time, omega * truth[:, 0] + truth[:, 1], truth[:, 2], truth[:, 3],
                         hold=hold, thresholds=thresholds)


def controller_config(controller='closed_loop', params=IDENTIFIED, **changes):
    """
    Return the :class:`CommanderConfig` of a named controller with the tuned defaults.

    Online identification is on (:class:`hip_reflex.estimation.adaptation.AdaptationConfig`,
    the LQR re-designed with the tuned weights), as in the nodes; pass
    ``adaptation=AdaptationConfig(enabled=False)`` for the fixed tuned gain.
    ``changes`` override fields (e.g. ``torque_headroom``, ``lqr_gain``).
    """
    values = {'lqr_gain': tuned_gain(params), 'control_period': 0.001,
              'torque_headroom': TORQUE_HEADROOM, 'theta_max': THETA_MAX, 'mu': MU,
              'controller': controller, 'adaptation': AdaptationConfig(),
              'lqr_weights': (TUNED_Q, TUNED_R)}
    values.update(changes)
    return CommanderConfig(**values)


def _noisy(rng, value, sigma):
    if sigma == 0.0 or rng is None:
        return value
    return value + rng.normal(0.0, sigma, np.shape(value))


def run_episode(config: CommanderConfig, push: Push, *, duration=3.0, seed=None,
                noise=SensorNoise(), params=IDENTIFIED, model=None, plant=None,
                second_push: Optional[Tuple[float, float, float]] = None,
                detector_config=DetectorConfig(), record=True, stop_on_recovery=None):
    """
    Run one closed-loop episode on the simulated biped.

    Parameters
    ----------
    config : CommanderConfig
        Controller (see :func:`controller_config`).
    push : hip_reflex.eval.episode.Push
        The push at ``t = 0``: the perturbed state it leaves.
    duration : float
        Simulated time [s].
    seed : int or None
        Seed of the sensor noise (None: no noise).
    noise : SensorNoise
        Noise levels.
    params : LipfmParams
        Model of the controller and detector (default: identified).
    model : RobotModel, optional
        Robot for the estimator and height hold (default ``RobotModel()``).
    plant : BipedPlant, optional
        Reuse a plant (it is reset); default: a new SEA plant, closed after.
    second_push : (t, delta_x_dot, delta_theta_dot), optional
        An impulse at time ``t`` [s].
    detector_config : DetectorConfig
        Push detector settings.
    record : bool
        Keep the estimate and modes series.
    stop_on_recovery : float, optional
        End early once recovered for this long [s] (faster sweeps).

    Returns
    -------
    EpisodeResult

    """
    if not isinstance(push, Push):
        raise ValueError(f'push must be a hip_reflex.eval.episode.Push, got {push!r}')
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration must be finite and > 0, got {duration!r}')
    model = RobotModel() if model is None else model
    own = plant is None
    if own:
        from sim_bridge.plant import BipedPlant
        plant = BipedPlant()
    rng = None if seed is None else np.random.default_rng(seed)
    try:
        perturbation = {'x': push.dx, 'x_dot': push.dx_dot, 'theta': push.pitch,
                        'theta_dot': push.dtheta_dot}
        obs = plant.reset(**perturbation)
        estimator = Estimator(model)
        detector = PushDetector(params, detector_config)
        commander = Commander(model, config, params)
        n = int(round(duration / plant.time_step))
        time = np.empty(n)
        truth = np.empty((n, 4))
        estimate = np.empty((n, 4))
        tau = np.empty(n)
        modes = []
        events = 0
        switches = 0
        last_mode = None
        fallen = False
        push_tick = None if second_push is None else int(round(second_push[0] / plant.time_step))
        omega = params.omega
        k_used = 0
        primitives = []  # (start stamp, primitive) of each plan the Commander followed
        ok_since = None
        for k in range(n):
            if k == push_tick:
                plant.apply_impulse(delta_x_dot=second_push[1], delta_theta_dot=second_push[2])
                obs = plant.observe()
            j, imu = obs.joints, obs.imu
            position = _noisy(rng, j.position, noise.joint_position)
            velocity = _noisy(rng, j.velocity, noise.joint_velocity)
            gyro = _noisy(rng, imu.angular_velocity_body, noise.gyro)
            quat = imu.orientation_xyzw
            estimator.update_joints(JointSample(obs.time, j.names, position, velocity, j.effort))
            estimator.update_imu(ImuSample(obs.time, quat, gyro, imu.linear_acceleration_body))
            state = estimator.state
            event = (detector.update(state, commander.com_offset_for(state))
                     if state is not None else None)
            events += event is not None
            cmd = commander.tick(obs.time, state, event)
            t_truth = obs.truth
            time[k] = obs.time
            truth[k] = (t_truth.com_position_world[0] - t_truth.foot_position_world[0],
                        t_truth.com_velocity_world[0], t_truth.trunk_pitch,
                        t_truth.trunk_pitch_rate)
            tau[k] = cmd.tau
            if cmd.primitive is not None and (
                    not primitives or primitives[-1][1] is not cmd.primitive
                    or primitives[-1][0] != cmd.primitive_start):
                primitives.append((cmd.primitive_start, cmd.primitive))
            if record:
                estimate[k] = (state.x, state.x_dot, state.theta, state.theta_dot) \
                    if state is not None else np.nan
                modes.append(cmd.mode.value)
            if cmd.mode is not last_mode:
                switches += last_mode is not None
                last_mode = cmd.mode
            k_used = k + 1
            if t_truth.fallen:
                fallen = True
                break
            if stop_on_recovery is not None and (push_tick is None or k > push_tick):
                s = omega * truth[k, 0] + truth[k, 1]
                ok = (abs(s) < RECOVERY[0] and abs(truth[k, 2]) < RECOVERY[1]
                      and abs(truth[k, 3]) < RECOVERY[2])
                ok_since = (ok_since if ok_since is not None else obs.time) if ok else None
                if ok_since is not None and obs.time - ok_since >= stop_on_recovery:
                    break
            obs = plant.step(cmd.efforts)
        time, truth, tau = time[:k_used], truth[:k_used], tau[:k_used]
        estimate = estimate[:k_used]
        hold = HOLD if stop_on_recovery is None else min(HOLD, stop_on_recovery)
        rec = None if fallen else recovery_time(time, truth, omega, hold=hold)
        return EpisodeResult(time=time, truth=truth, estimate=estimate, tau=tau, modes=modes,
                             events=events, fallen=fallen, recovery_time=rec,
                             peak_pitch=float(np.max(np.abs(truth[:, 2]))),
                             mode_switches=switches, info={'primitives': primitives})
    finally:
        if own:
            plant.close()
