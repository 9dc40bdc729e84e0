"""
The simulated SEA biped in PyBullet, usable from Python without ROS.

``BipedPlant`` is the contract with the ROS bridge node: reset, step with joint
efforts, observe joints / IMU / ground truth, push, impulse, render, close.
Frames, joint zeros and signs follow docs/conventions.md. Its parts: the world
(:mod:`sim_bridge.bullet_world`), the actuators (:mod:`sim_bridge.sea`), the
sensors and fall detector (:mod:`sim_bridge.sensing`), the disturbances
(:mod:`sim_bridge.disturbances`); the readings it returns are in
:mod:`sim_bridge.observation`, the runaway guard in :mod:`sim_bridge.runaway`.
"""

import numpy as np

from sim_bridge import kinematics
from sim_bridge.bullet_world import build_world, import_pybullet
from sim_bridge.config import SimConfig
from sim_bridge.disturbances import impulse_joint_velocities, TrunkPush
from sim_bridge.observation import GroundTruth, ImuReading, JointReading, Observation
from sim_bridge.plant_inputs import effort_command, finite_scalar, PlantInputError
from sim_bridge.runaway import RUNAWAY_HEIGHT, runaway_reason, RUNAWAY_SPEED
from sim_bridge.sea import ActuatorBank
from sim_bridge.sensing import PlantSensors

__all__ = ['BipedPlant', 'GroundTruth', 'ImuReading', 'JointReading', 'Observation',
           'PlantInputError', 'RUNAWAY_HEIGHT', 'RUNAWAY_SPEED', 'runaway_reason',
           'STANDING_PENETRATION']

# [m] Bullet's steady contact penetration of the foot sphere under the robot's
# weight; reset starts there, otherwise the first step is a free fall (Bullet
# creates no contact at exactly zero distance).
STANDING_PENETRATION = 1e-5


class BipedPlant:
    """
    Planar 4-DoF point-foot biped with series elastic actuators (PyBullet).

    Parameters
    ----------
    config : SimConfig, optional
        Robot and actuator parameters (defaults = config/sim.yaml).
    gui : bool
        Open the PyBullet GUI instead of the headless DIRECT server.

    Notes
    -----
    Every PyBullet call goes through this plant's own client id, so several
    plants can live in one process. The default joint motors are disabled and
    the joints are driven by TORQUE_CONTROL with the actuator output.

    """

    def __init__(self, config: SimConfig | None = None, *, gui: bool = False):
        if config is None:
            config = SimConfig()
        if not isinstance(config, SimConfig):
            raise PlantInputError(f'config must be a SimConfig, got {type(config).__name__}')
        p, pybullet_data = import_pybullet()
        self._p = p
        self.config = config
        self.joint_names = config.joint_names
        self.time_step = config.time_step  # [s]
        self.time = 0.0  # [s]
        world = build_world(p, pybullet_data, config, gui)
        self._client, self._body = world.client, world.body
        self._planar, self._actuated = world.planar, world.actuated
        self._all_joints, self._trunk_link = world.all_joints, world.trunk_link
        params = [config.hip_actuator, config.knee_actuator] * 2
        self._actuators = ActuatorBank(params, config.time_step, config.actuator_mode)
        self._sensors = PlantSensors(p, world, config, self._actuators)
        self._q_stand = kinematics.solve_posture(config)
        self._push = TrunkPush()
        self._closed = False
        self.reset()

    # ----------------------------------------------------------------- basics
    @property
    def client_id(self) -> int:
        """Return the PyBullet client id of this plant."""
        return self._client

    @property
    def body_id(self) -> int:
        """Return the PyBullet body id of the robot."""
        return self._body

    @property
    def standing_joint_positions(self) -> np.ndarray:
        """Joint angles of the standing posture at rest, joint order [rad]."""
        return self._q_stand[3:].copy()

    @property
    def standing_efforts(self) -> np.ndarray:
        """Return the static joint torques of the reset posture (knees carry m g / 2) [N m]."""
        return self._preload.copy()

    def _check_open(self):
        if self._closed:
            raise RuntimeError('BipedPlant is closed')

    # ------------------------------------------------------------------ reset
    def reset(self, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0) -> Observation:
        """
        Stand at rest with the feet at world x = 0, then apply a LIPFM perturbation.

        Parameters
        ----------
        x : float
            Whole-robot CoM x minus foot x [m].
        x_dot : float
            CoM x velocity [m/s] (the feet stay at rest, CoM height rate 0).
        theta, theta_dot : float
            Trunk pitch [rad] and rate [rad/s]; the hips counter-rotate so the
            feet stay on their contact points and the CoM stays at z0.

        Returns
        -------
        Observation

        """
        self._check_open()
        vals = [finite_scalar(n, v) for n, v in
                (('x', x), ('x_dot', x_dot), ('theta', theta), ('theta_dot', theta_dot))]
        x, x_dot, theta, theta_dot = vals
        if abs(theta) >= self.config.fall_pitch_limit:
            raise PlantInputError(
                f'theta={theta!r} is beyond fall_pitch_limit {self.config.fall_pitch_limit}')
        cfg = self.config
        try:
            q = kinematics.solve_posture(cfg, x=x, theta=theta)
            qd = kinematics.solve_velocity(cfg, q, np.array([x_dot, 0.0]), theta_dot)
        except kinematics.KinematicsError as exc:
            raise PlantInputError(str(exc)) from exc
        q_sim = q.copy()
        q_sim[1] -= STANDING_PENETRATION
        self._set_state(q_sim, qd)
        g, m, z0 = cfg.gravity, cfg.total_mass, cfg.com_height
        fz = 0.5 * m * g
        preload = kinematics.static_joint_torques(cfg, q, np.array([x * fz / z0, fz]))
        preload[[0, 2]] = 0.0
        self._preload = preload
        self._actuators.reset(q[3:], qd[3:], preload)
        self.time = 0.0
        self._steps = 0
        self._push.stop()
        self._obs = self._sensors.reset(self.time)
        return self._obs

    def _set_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        p, cid = self._p, self._client
        for j, pos, vel in zip(self._all_joints, q, qd):
            p.resetJointState(self._body, j, float(pos), float(vel), physicsClientId=cid)

    # ------------------------------------------------------------------- step
    def step(self, joint_efforts) -> Observation:
        """
        Advance one physics step with the commanded joint efforts.

        Parameters
        ----------
        joint_efforts : array-like, shape (4,)
            Effort command per joint in ``joint_names`` order [N m] (URDF
            convention: on the child link about +y).

        Returns
        -------
        Observation

        Raises
        ------
        PlantInputError
            Wrong length or a non-finite value (the message names it).

        """
        self._check_open()
        cmd_list = effort_command(joint_efforts, self.joint_names)
        p, cid = self._p, self._client
        q, qd = self._sensors.q, self._sensors.qd
        applied = self._actuators.step_list(cmd_list, q[3:], qd[3:])
        p.setJointMotorControlArray(self._body, self._actuated, p.TORQUE_CONTROL,
                                    forces=applied, physicsClientId=cid)
        self._push.apply(p, cid, self._body, self._trunk_link, q[0], q[1])
        p.stepSimulation(physicsClientId=cid)
        self._steps += 1
        self.time = self._steps * self.time_step
        self._obs = self._sensors.read(self.time)
        return self._obs

    def observe(self) -> Observation:
        """Return the observation of the current state (as after the last step)."""
        self._check_open()
        return self._obs

    # ----------------------------------------------------------- disturbances
    def apply_push(self, force_world, torque_world, duration) -> None:
        """
        Apply a constant wrench at the trunk CoM for ``duration`` of sim time.

        Parameters
        ----------
        force_world : array-like (3,)
            Force in world [N].
        torque_world : array-like (3,)
            Torque in world [N m] (pitch about +y).
        duration : float
            [s], > 0; rounded to whole physics steps (at least one).

        """
        self._check_open()
        self._push.start(force_world, torque_world, duration, self.time_step)

    def apply_impulse(self, delta_x_dot=0.0, delta_theta_dot=0.0) -> None:
        """
        Change the whole-robot CoM x velocity and the trunk pitch rate at once.

        The joint velocities change so that both feet stay at rest and the CoM
        height rate is unchanged (the legs follow consistently); the SEA motors
        move with their joints (spring deflection rate unchanged).

        Parameters
        ----------
        delta_x_dot : float
            [m/s] added to the CoM x velocity.
        delta_theta_dot : float
            [rad/s] added to the trunk pitch rate.

        """
        self._check_open()
        q, qd = self._sensors.q, self._sensors.qd
        dqd = impulse_joint_velocities(self.config, q, delta_x_dot, delta_theta_dot)
        self._set_state(q, np.array(qd) + dqd)
        self._actuators.motor_velocity = self._actuators.motor_velocity + dqd[3:]
        # The next IMU sample sees the velocity jump.
        self._obs = self._sensors.read(self.time, keep_imu_reference=True)

    # ---------------------------------------------------------------- render
    def render(self, width=320, height=240) -> np.ndarray:
        """
        Render an RGB image (TinyRenderer) from +y looking along -y at the trunk.

        Returns
        -------
        numpy.ndarray
            (height, width, 3) uint8.

        """
        self._check_open()
        for name, value in (('width', width), ('height', height)):
            if not isinstance(value, (int, np.integer)) or not 8 <= value <= 4096:
                raise PlantInputError(f'{name} must be an integer in [8, 4096], got {value!r}')
        p, cid = self._p, self._client
        target = [self._sensors.q[0], 0.0, 0.3]
        view = p.computeViewMatrix(cameraEyePosition=[target[0], 1.6, 0.35],
                                   cameraTargetPosition=target, cameraUpVector=[0, 0, 1],
                                   physicsClientId=cid)
        proj = p.computeProjectionMatrixFOV(fov=35.0, aspect=width / height, nearVal=0.05,
                                            farVal=10.0, physicsClientId=cid)
        img = p.getCameraImage(int(width), int(height), view, proj,
                               renderer=p.ER_TINY_RENDERER, physicsClientId=cid)
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(int(height), int(width), 4)
        return np.ascontiguousarray(rgba[:, :, :3])

    # ----------------------------------------------------------------- close
    def close(self) -> None:
        """Disconnect from the physics server (idempotent)."""
        if not self._closed:
            self._closed = True
            try:
                self._p.disconnect(physicsClientId=self._client)
            except Exception:  # noqa: BLE001 - server already gone
                pass

    def __enter__(self) -> 'BipedPlant':
        """Context manager entry."""
        return self

    def __exit__(self, *exc) -> None:
        """Close on exit."""
        self.close()
