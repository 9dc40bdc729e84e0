"""
The simulated SEA biped in PyBullet, usable from Python without ROS.

``BipedPlant`` is the contract with the ROS bridge node: reset, step with joint
efforts, observe joints / IMU / ground truth, push, impulse, render, close.
Frames, joint zeros and signs follow docs/conventions.md.
"""

from dataclasses import dataclass
import math
import os
import tempfile

import numpy as np

from sim_bridge import kinematics
from sim_bridge.config import SimConfig
from sim_bridge.sea import ActuatorBank
from sim_bridge.urdf_model import build_urdf, leg_link_names, PLANAR_JOINTS


# [m] Bullet's steady contact penetration of the foot sphere under the robot's
# weight; reset starts there, otherwise the first step is a free fall (Bullet
# creates no contact at exactly zero distance).
STANDING_PENETRATION = 1e-5


class PlantInputError(ValueError):
    """A command or disturbance given to the plant is malformed."""


def _import_pybullet():
    try:
        import pybullet
        import pybullet_data
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            'sim_bridge needs pybullet: pip install pybullet==3.2.7') from exc
    return pybullet, pybullet_data


@dataclass(frozen=True)
class JointReading:
    """Joint states in ``names`` order: [rad], [rad/s], effort = spring torque [N m]."""

    names: tuple
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class ImuReading:
    """
    IMU at the trunk CoM, axes of the trunk link.

    ``orientation_xyzw`` trunk-to-world quaternion; ``angular_velocity_body``
    [rad/s] in the trunk frame; ``linear_acceleration_body`` [m/s^2] specific
    force (``a - g``, so ``+g`` up at rest) in the trunk frame, from the change
    of the trunk CoM velocity over the last step.
    """

    orientation_xyzw: np.ndarray
    angular_velocity_body: np.ndarray
    linear_acceleration_body: np.ndarray


@dataclass(frozen=True)
class GroundTruth:
    """
    Simulator truth.

    ``com_position_world``/``com_velocity_world``: whole-robot CoM (trunk and
    legs) [m], [m/s]; ``foot_position_world``: mean of both foot-sphere centres
    [m]; ``trunk_pitch`` [rad], ``trunk_pitch_rate`` [rad/s];
    ``foot_contact_force_world``: total ground reaction force on the feet [N];
    ``fallen``: latched until reset (pitch beyond the limit, trunk or thigh
    touching the ground, or both feet airborne too long).
    """

    com_position_world: np.ndarray
    com_velocity_world: np.ndarray
    foot_position_world: np.ndarray
    trunk_pitch: float
    trunk_pitch_rate: float
    foot_contact_force_world: np.ndarray
    fallen: bool

    @property
    def lipfm_state(self) -> np.ndarray:
        """
        Return the LIPFM state ``(x, x_dot, theta, theta_dot)`` from the truth.

        ``x`` = CoM x minus foot-centre x [m], ``x_dot`` = CoM x velocity [m/s]
        (the foot is at rest while standing), pitch [rad] and rate [rad/s].
        """
        return np.array([self.com_position_world[0] - self.foot_position_world[0],
                         self.com_velocity_world[0], self.trunk_pitch, self.trunk_pitch_rate])


#: A state beyond these is a numerical blow-up, not a robot: |CoM velocity| [m/s] and
#: CoM height [m] (the robot stands at 0.4 m; no push of it comes near either).
RUNAWAY_SPEED = 10.0
RUNAWAY_HEIGHT = 2.0


def runaway_reason(truth: 'GroundTruth', max_speed: float = RUNAWAY_SPEED,
                   max_height: float = RUNAWAY_HEIGHT) -> str:
    """
    Return why ``truth`` is a runaway simulation state, or '' if it is not.

    Runaway: a non-finite CoM position, velocity, pitch or rate, a CoM speed
    above ``max_speed`` [m/s], or a CoM higher than ``max_height`` [m]
    (PyBullet can blow up after a fall: a contact solved badly launches the
    body; nothing physical moves this robot that fast or that high).
    """
    values = (*truth.com_position_world, *truth.com_velocity_world, truth.trunk_pitch,
              truth.trunk_pitch_rate)
    if not all(math.isfinite(float(v)) for v in values):
        return f'non-finite state {[float(v) for v in values]}'
    vx, vy, vz = (float(v) for v in truth.com_velocity_world)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    if speed > max_speed:
        return f'CoM speed {speed:.3g} m/s > {max_speed:g} m/s'
    height = float(truth.com_position_world[2])
    if height > max_height:
        return f'CoM height {height:.3g} m > {max_height:g} m'
    return ''


@dataclass(frozen=True)
class Observation:
    """Everything the plant reports after a step, at simulated ``time`` [s]."""

    time: float
    joints: JointReading
    imu: ImuReading
    truth: GroundTruth


def _finite_vector(name: str, value, length: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlantInputError(f'{name} must be numeric, got {value!r}') from exc
    if arr.shape != (length,):
        raise PlantInputError(
            f'{name} must have shape ({length},), got shape {arr.shape} ({value!r})')
    bad = np.nonzero(~np.isfinite(arr))[0]
    if bad.size:
        raise PlantInputError(f'{name}[{bad[0]}] is not finite: {arr[bad[0]]!r}')
    return arr


def _finite_scalar(name: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise PlantInputError(f'{name} must be a number, got {value!r}') from exc
    if not math.isfinite(out):
        raise PlantInputError(f'{name} must be finite, got {value!r}')
    return out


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
        p, pybullet_data = _import_pybullet()
        self._p = p
        self.config = config
        self.joint_names = config.joint_names
        self.time_step = config.time_step  # [s]
        self.time = 0.0  # [s]
        self._client = p.connect(p.GUI if gui else p.DIRECT)
        if self._client < 0:
            raise RuntimeError('could not connect to a PyBullet physics server')
        cid = self._client
        p.setGravity(0.0, 0.0, -config.gravity, physicsClientId=cid)
        p.setTimeStep(config.time_step, physicsClientId=cid)
        # Pyramid friction: with the normal along z Bullet's friction directions
        # are world x and y, so |F_x| <= mu F_z holds exactly for planar motion,
        # and the step is ~2x faster than with the cone.
        p.setPhysicsEngineParameter(enableConeFriction=0, physicsClientId=cid)
        self._plane = p.loadURDF(os.path.join(pybullet_data.getDataPath(), 'plane.urdf'),
                                 physicsClientId=cid)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, 'biped.urdf')
            with open(path, 'w') as handle:
                handle.write(build_urdf(config))
            self._body = p.loadURDF(path, useFixedBase=True,
                                    flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        index = {}
        for j in range(p.getNumJoints(self._body, physicsClientId=cid)):
            info = p.getJointInfo(self._body, j, physicsClientId=cid)
            index[info[1].decode()] = j
            index['link:' + info[12].decode()] = j
        self._planar = [index[n] for n in PLANAR_JOINTS]
        self._actuated = [index[n] for n in self.joint_names]
        self._all_joints = self._planar + self._actuated
        self._trunk_link = index['link:trunk']
        self._leg_links = [index['link:' + n] for side in ('left', 'right')
                           for n in leg_link_names(side)]  # thigh_l, shank_l, thigh_r, shank_r
        self._shank_links = {self._leg_links[1], self._leg_links[3]}
        self._bad_contact_links = {self._trunk_link, self._leg_links[0], self._leg_links[2]}
        self._state_links = [self._trunk_link] + self._leg_links
        masses = np.array([config.trunk_mass, config.thigh_mass, config.shank_mass,
                           config.thigh_mass, config.shank_mass])
        # Slider links (2 g) are left out of the whole-robot CoM.
        self._mass_fraction_list = (masses / masses.sum()).tolist()
        p.setJointMotorControlArray(self._body, self._all_joints, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self._all_joints),
                                    physicsClientId=cid)
        for link in [-1] + list(range(p.getNumJoints(self._body, physicsClientId=cid))):
            # Bullet multiplies the two bodies' coefficients: robot 1.0 x ground mu.
            p.changeDynamics(self._body, link, lateralFriction=1.0, restitution=0.0,
                             rollingFriction=0.0, spinningFriction=0.0,
                             linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             physicsClientId=cid)
        p.changeDynamics(self._plane, -1, lateralFriction=config.ground_friction,
                         restitution=0.0, physicsClientId=cid)
        params = [config.hip_actuator, config.knee_actuator] * 2
        self._actuators = ActuatorBank(params, config.time_step, config.actuator_mode)
        self._q_stand = kinematics.solve_posture(config)
        self._push_force = np.zeros(3)
        self._push_torque = np.zeros(3)
        self._push_steps = 0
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
        vals = [_finite_scalar(n, v) for n, v in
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
        self._push_steps = 0
        self._airborne_time = 0.0
        self._fallen = False
        self._prev_trunk_velocity = None
        # Contact points are those of the last physics step until the next one:
        # recompute them for the reset posture, or a reset after a fall would
        # read the fallen robot's trunk/knee contacts and latch a fall at once.
        self._p.performCollisionDetection(physicsClientId=self._client)
        self._obs = self._build_observation()
        # Contact points exist only after a physics step: do not count the
        # reset observation as airborne (its contact force reads zero).
        self._airborne_time = 0.0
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
        try:
            cmd = np.asarray(joint_efforts, dtype=float)
        except (TypeError, ValueError) as exc:
            raise PlantInputError(f'joint_efforts must be numeric, got {joint_efforts!r}') \
                from exc
        if cmd.shape != (4,):
            raise PlantInputError(
                f'joint_efforts must have 4 entries {self.joint_names}, got shape {cmd.shape}')
        cmd_list = cmd.tolist()
        if not all(math.isfinite(v) for v in cmd_list):
            i = next(i for i, v in enumerate(cmd_list) if not math.isfinite(v))
            raise PlantInputError(
                f'joint_efforts[{i}] ({self.joint_names[i]}) is not finite: {cmd_list[i]!r}')
        p, cid = self._p, self._client
        q, qd = self._q_list, self._qd_list
        applied = self._actuators.step_list(cmd_list, q[3:], qd[3:])
        p.setJointMotorControlArray(self._body, self._actuated, p.TORQUE_CONTROL,
                                    forces=applied, physicsClientId=cid)
        if self._push_steps > 0:
            trunk_pos = [q[0], 0.0, q[1]]  # trunk CoM = trunk frame origin
            p.applyExternalForce(self._body, self._trunk_link, self._push_force.tolist(),
                                 trunk_pos, p.WORLD_FRAME, physicsClientId=cid)
            p.applyExternalTorque(self._body, self._trunk_link, self._push_torque.tolist(),
                                  p.WORLD_FRAME, physicsClientId=cid)
            self._push_steps -= 1
        p.stepSimulation(physicsClientId=cid)
        self._steps += 1
        self.time = self._steps * self.time_step
        self._obs = self._build_observation()
        return self._obs

    def observe(self) -> Observation:
        """Return the observation of the current state (as after the last step)."""
        self._check_open()
        return self._obs

    # ------------------------------------------------------------ observation
    def _build_observation(self) -> Observation:
        # Plain floats on the hot path (numpy's per-call overhead dominates for
        # 3-vectors); arrays only for the returned readings.
        p, cid, cfg = self._p, self._client, self.config
        states = p.getJointStates(self._body, self._all_joints, physicsClientId=cid)
        q = [st[0] for st in states]
        qd = [st[1] for st in states]
        self._q_list, self._qd_list = q, qd
        links = p.getLinkStates(self._body, self._state_links, computeLinkVelocity=1,
                                physicsClientId=cid)
        # Link CoM positions / velocities (PyBullet truth) -> whole-robot CoM.
        cx = cy = cz = vx_c = vy_c = vz_c = 0.0
        for f, ls in zip(self._mass_fraction_list, links):
            pos, vel = ls[0], ls[6]
            cx += f * pos[0]
            cy += f * pos[1]
            cz += f * pos[2]
            vx_c += f * vel[0]
            vy_c += f * vel[1]
            vz_c += f * vel[2]
        trunk = links[0]
        pitch = q[2]
        c, s = math.cos(pitch), math.sin(pitch)
        # Planar: the trunk rotates about +y only, R = R_y(pitch); body = R^T world.
        wx, wy, wz = trunk[7]
        vx, vy, vz = trunk[6]
        prev = self._prev_trunk_velocity
        if prev is None:
            ax = ay = az = 0.0
        else:
            inv = 1.0 / self.time_step
            ax, ay, az = (vx - prev[0]) * inv, (vy - prev[1]) * inv, (vz - prev[2]) * inv
        self._prev_trunk_velocity = (vx, vy, vz)
        az += cfg.gravity
        # Foot centres: shank frame origin (knee) + l2 along the shank's -z.
        l2 = cfg.shank_length
        phi_l = pitch + q[3] + q[4]
        phi_r = pitch + q[5] + q[6]
        kl, kr = links[2][4], links[4][4]
        fx = fy = fz = 0.0
        foot_contact = False
        bad_contact = False
        for cp in p.getContactPoints(bodyA=self._body, bodyB=self._plane, physicsClientId=cid):
            link = cp[3]
            if link in self._shank_links:
                foot_contact = True
                n, f1, d1, f2, d2 = cp[9], cp[10], cp[11], cp[12], cp[13]
                nrm = cp[7]
                # Normal force along the normal on B (ground -> robot); the
                # lateral friction forces come out as acting on B, so minus.
                fx += n * nrm[0] - f1 * d1[0] - f2 * d2[0]
                fy += n * nrm[1] - f1 * d1[1] - f2 * d2[1]
                fz += n * nrm[2] - f1 * d1[2] - f2 * d2[2]
            elif link in self._bad_contact_links:
                bad_contact = True
        if foot_contact:
            self._airborne_time = 0.0
        else:
            self._airborne_time += self.time_step
        if (abs(pitch) > cfg.fall_pitch_limit or bad_contact
                or self._airborne_time > cfg.fall_airborne_time):
            self._fallen = True
        qj, vj = q[3:], qd[3:]
        effort = self._actuators.measured_torque(qj, vj)
        return Observation(
            time=self.time,
            joints=JointReading(self.joint_names, np.array(qj), np.array(vj), effort),
            imu=ImuReading(np.array(trunk[5]),
                           np.array([c * wx - s * wz, wy, s * wx + c * wz]),
                           np.array([c * ax - s * az, ay, s * ax + c * az])),
            truth=GroundTruth(
                np.array([cx, cy, cz]), np.array([vx_c, vy_c, vz_c]),
                np.array([0.5 * (kl[0] + kr[0] - l2 * (math.sin(phi_l) + math.sin(phi_r))),
                          0.5 * (kl[1] + kr[1]),
                          0.5 * (kl[2] + kr[2] - l2 * (math.cos(phi_l) + math.cos(phi_r)))]),
                pitch, qd[2], np.array([fx, fy, fz]), self._fallen))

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
        force = _finite_vector('force_world', force_world, 3)
        torque = _finite_vector('torque_world', torque_world, 3)
        dur = _finite_scalar('duration', duration)
        if dur <= 0.0:
            raise PlantInputError(f'duration must be > 0, got {duration!r}')
        self._push_force = force
        self._push_torque = torque
        self._push_steps = max(1, int(round(dur / self.time_step)))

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
        dxd = _finite_scalar('delta_x_dot', delta_x_dot)
        dtd = _finite_scalar('delta_theta_dot', delta_theta_dot)
        try:
            dqd = kinematics.solve_velocity(self.config, np.array(self._q_list),
                                            np.array([dxd, 0.0]), dtd)
        except kinematics.KinematicsError as exc:
            raise PlantInputError(f'cannot apply impulse: {exc}') from exc
        qd = np.array(self._qd_list) + dqd
        self._set_state(self._q_list, qd)
        self._actuators.motor_velocity = self._actuators.motor_velocity + dqd[3:]
        prev = self._prev_trunk_velocity
        self._obs = self._build_observation()
        self._prev_trunk_velocity = prev  # the next IMU sample sees the velocity jump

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
        target = [self._q_list[0], 0.0, 0.3]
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
