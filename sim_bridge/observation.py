"""
What the simulated biped reports after a step: joint, IMU and ground-truth readings.

Frozen dataclasses of numpy arrays, filled by :mod:`sim_bridge.sensing` and
read by the ROS bridge and the evaluation. Frames, joint zeros and signs
follow docs/conventions.md.
"""

from dataclasses import dataclass

import numpy as np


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


@dataclass(frozen=True)
class Observation:
    """Everything the plant reports after a step, at simulated ``time`` [s]."""

    time: float
    joints: JointReading
    imu: ImuReading
    truth: GroundTruth
