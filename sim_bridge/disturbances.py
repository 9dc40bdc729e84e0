"""
Disturbances of the simulated biped: a wrench held on the trunk, an instant velocity change.

:class:`TrunkPush` holds a world-frame force and torque at the trunk CoM for
a whole number of physics steps. :func:`impulse_joint_velocities` gives the
joint velocity change of an impulse on the CoM x velocity and the trunk pitch
rate with both feet staying at rest.
"""

import numpy as np

from sim_bridge import kinematics
from sim_bridge.config import SimConfig
from sim_bridge.plant_inputs import finite_scalar, finite_vector, PlantInputError


class TrunkPush:
    """A constant wrench at the trunk CoM, applied before each of the next physics steps."""

    def __init__(self):
        self._force = np.zeros(3)
        self._torque = np.zeros(3)
        self._steps = 0

    def start(self, force_world, torque_world, duration, time_step: float) -> None:
        """
        Hold ``force_world`` [N] and ``torque_world`` [N m] for ``duration`` [s].

        The duration must be > 0; it is rounded to whole steps of ``time_step``
        (at least one). A push in progress is replaced.
        """
        force = finite_vector('force_world', force_world, 3)
        torque = finite_vector('torque_world', torque_world, 3)
        dur = finite_scalar('duration', duration)
        if dur <= 0.0:
            raise PlantInputError(f'duration must be > 0, got {duration!r}')
        self._force = force
        self._torque = torque
        self._steps = max(1, int(round(dur / time_step)))

    def stop(self) -> None:
        """End the push in progress, if any."""
        self._steps = 0

    def apply(self, p, client: int, body: int, trunk_link: int, trunk_x: float,
              trunk_z: float) -> None:
        """Apply the wrench for the coming step at the trunk frame (``trunk_x``, ``trunk_z``)."""
        if self._steps > 0:
            trunk_pos = [trunk_x, 0.0, trunk_z]  # the trunk frame origin (hip axis)
            p.applyExternalForce(body, trunk_link, self._force.tolist(),
                                 trunk_pos, p.WORLD_FRAME, physicsClientId=client)
            p.applyExternalTorque(body, trunk_link, self._torque.tolist(),
                                  p.WORLD_FRAME, physicsClientId=client)
            self._steps -= 1


def impulse_joint_velocities(config: SimConfig, q, delta_x_dot, delta_theta_dot) -> np.ndarray:
    """
    Return the joint velocity change of an impulse at the joint positions ``q``.

    The CoM x velocity changes by ``delta_x_dot`` [m/s] and the trunk pitch
    rate by ``delta_theta_dot`` [rad/s]; both feet stay at rest and the CoM
    height rate is unchanged.

    Raises
    ------
    PlantInputError
        A non-finite value, or a posture where the velocity has no solution.

    """
    dxd = finite_scalar('delta_x_dot', delta_x_dot)
    dtd = finite_scalar('delta_theta_dot', delta_theta_dot)
    try:
        return kinematics.solve_velocity(config, np.array(q), np.array([dxd, 0.0]), dtd)
    except kinematics.KinematicsError as exc:
        raise PlantInputError(f'cannot apply impulse: {exc}') from exc
