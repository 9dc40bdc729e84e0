"""
Reading the simulated biped from PyBullet: joints, IMU, ground truth and falls.

:class:`PlantSensors` turns the body's joint, link and contact states after a
physics step into an :class:`~sim_bridge.observation.Observation`: joint
efforts are the SEA spring torques, the IMU's specific force comes from the
change of the trunk CoM velocity over the step, the whole-robot CoM from the
link masses, the foot centres from the shank frames, the ground reaction force
from the foot contacts. It also holds the fall detector, latched until reset.
"""

import math

import numpy as np

from sim_bridge.bullet_world import BulletWorld
from sim_bridge.config import SimConfig
from sim_bridge.observation import GroundTruth, ImuReading, JointReading, Observation


class PlantSensors:
    """
    The plant's sensors and fall detector on one PyBullet body.

    Parameters
    ----------
    p : module
        ``pybullet``.
    world : BulletWorld
        The robot's ids and link indices.
    config : SimConfig
        Robot parameters (gravity, shank length, fall limits, joint names).
    actuators : sim_bridge.sea.ActuatorBank
        Gives the measured joint torques.

    Attributes
    ----------
    q, qd : list of float
        Planar base and joint positions / velocities of the last reading
        (``world.all_joints`` order).

    """

    def __init__(self, p, world: BulletWorld, config: SimConfig, actuators):
        self._p = p
        self._world = world
        self._config = config
        self._actuators = actuators
        self._time_step = config.time_step
        self.q = self.qd = None
        self._airborne_time = 0.0
        self._fallen = False
        self._prev_trunk_velocity = None

    def reset(self, time: float) -> Observation:
        """
        Clear the fall latch and the IMU's previous velocity, then read the state.

        Contact points are those of the last physics step until the next one:
        they are recomputed for the reset posture first, or a reset after a
        fall would read the fallen robot's trunk/knee contacts and latch a fall
        at once.
        """
        self._airborne_time = 0.0
        self._fallen = False
        self._prev_trunk_velocity = None
        self._p.performCollisionDetection(physicsClientId=self._world.client)
        obs = self.read(time)
        # Contact points exist only after a physics step: do not count the
        # reset observation as airborne (its contact force reads zero).
        self._airborne_time = 0.0
        return obs

    def read(self, time: float, keep_imu_reference: bool = False) -> Observation:
        """
        Return the observation of the body's current state at ``time`` [s].

        ``keep_imu_reference`` leaves the trunk velocity the next IMU sample is
        differenced against unchanged (after an impulse, so that the next
        sample sees the velocity jump).
        """
        # Plain floats on the hot path (numpy's per-call overhead dominates for
        # 3-vectors); arrays only for the returned readings.
        p, w, cfg = self._p, self._world, self._config
        cid = w.client
        states = p.getJointStates(w.body, w.all_joints, physicsClientId=cid)
        q = [st[0] for st in states]
        qd = [st[1] for st in states]
        self.q, self.qd = q, qd
        links = p.getLinkStates(w.body, w.state_links, computeLinkVelocity=1,
                                physicsClientId=cid)
        # Link CoM positions / velocities (PyBullet truth) -> whole-robot CoM.
        cx = cy = cz = vx_c = vy_c = vz_c = 0.0
        for f, ls in zip(w.mass_fractions, links):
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
            inv = 1.0 / self._time_step
            ax, ay, az = (vx - prev[0]) * inv, (vy - prev[1]) * inv, (vz - prev[2]) * inv
        if not keep_imu_reference:
            self._prev_trunk_velocity = (vx, vy, vz)
        az += cfg.gravity
        # Foot centres: shank frame origin (knee) + l2 along the shank's -z.
        l2 = cfg.shank_length
        phi_l = pitch + q[3] + q[4]
        phi_r = pitch + q[5] + q[6]
        kl, kr = links[2][4], links[4][4]
        fx, fy, fz = self._contacts(p, w, pitch)
        qj, vj = q[3:], qd[3:]
        effort = self._actuators.measured_torque(qj, vj)
        return Observation(
            time=time,
            joints=JointReading(cfg.joint_names, np.array(qj), np.array(vj), effort),
            imu=ImuReading(np.array(trunk[5]),
                           np.array([c * wx - s * wz, wy, s * wx + c * wz]),
                           np.array([c * ax - s * az, ay, s * ax + c * az])),
            truth=GroundTruth(
                np.array([cx, cy, cz]), np.array([vx_c, vy_c, vz_c]),
                np.array([0.5 * (kl[0] + kr[0] - l2 * (math.sin(phi_l) + math.sin(phi_r))),
                          0.5 * (kl[1] + kr[1]),
                          0.5 * (kl[2] + kr[2] - l2 * (math.cos(phi_l) + math.cos(phi_r)))]),
                pitch, qd[2], np.array([fx, fy, fz]), self._fallen))

    def _contacts(self, p, w: BulletWorld, pitch: float) -> tuple:
        """Return the ground reaction force on the feet [N]; update the fall detector."""
        cfg = self._config
        fx = fy = fz = 0.0
        foot_contact = False
        bad_contact = False
        for cp in p.getContactPoints(bodyA=w.body, bodyB=w.plane, physicsClientId=w.client):
            link = cp[3]
            if link in w.shank_links:
                foot_contact = True
                n, f1, d1, f2, d2 = cp[9], cp[10], cp[11], cp[12], cp[13]
                nrm = cp[7]
                # Normal force along the normal on B (ground -> robot); the
                # lateral friction forces come out as acting on B, so minus.
                fx += n * nrm[0] - f1 * d1[0] - f2 * d2[0]
                fy += n * nrm[1] - f1 * d1[1] - f2 * d2[1]
                fz += n * nrm[2] - f1 * d1[2] - f2 * d2[2]
            elif link in w.bad_contact_links:
                bad_contact = True
        if foot_contact:
            self._airborne_time = 0.0
        else:
            self._airborne_time += self._time_step
        if (abs(pitch) > cfg.fall_pitch_limit or bad_contact
                or self._airborne_time > cfg.fall_airborne_time):
            self._fallen = True
        return fx, fy, fz
