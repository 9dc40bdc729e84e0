"""
The planar 4-DoF biped as the reflex sees it (docs/simulation.md).

One frozen dataclass, :class:`RobotModel`, holds the masses, lengths, limits
and joint names shared by the estimator, the virtual-leg height hold and the
controllers.  It is validated on construction, so every consumer can trust it.
Frames and signs follow ``docs/conventions.md``.
"""

from dataclasses import dataclass, fields
from functools import cached_property
import math
from typing import Any, Mapping

from hip_reflex.errors import InvalidInput

#: The joint roles, in the order in which :attr:`RobotModel.joint_names`
#: lists the robot's names for them (and in which efforts are returned).
JOINT_ROLES = ('left_hip', 'left_knee', 'right_hip', 'right_knee')


class InvalidRobotModel(InvalidInput):
    """A robot-model value is missing, non-finite, out of range or malformed."""


@dataclass(frozen=True)
class RobotModel:
    """
    Masses, lengths and limits of the planar biped.

    Both legs are alike and hang side by side at the same x; each link's
    centre of mass is at mid-link; the hip joint is at the trunk CoM.

    Attributes
    ----------
    trunk_mass : float
        Trunk mass [kg].
    trunk_inertia : float
        Trunk pitch inertia about its CoM [kg m^2] (the LIPFM's J).
    thigh_length, shank_length : float
        Hip-knee and knee-foot-centre distances [m].
    thigh_mass, shank_mass : float
        Mass of one thigh and one shank [kg] (per leg).
    leg_count : int
        Number of legs carrying the robot side by side (2).
    foot_radius : float
        Radius of the foot sphere [m]; the contact point is this far below
        the foot centre.
    com_height : float
        Target whole-robot CoM height above the ground [m] (the LIPFM z0).
    hip_torque_limit : float
        Limit of the *total* hip torque on the trunk [N m] (the LIPFM
        tau_max); each hip joint is limited to ``hip_torque_limit/leg_count``.
    knee_torque_limit : float
        Limit of *each* knee joint's effort [N m].
    gravity : float
        Gravitational acceleration [m/s^2].
    joint_names : tuple of str
        The robot's names for the four joints, in the role order
        ``JOINT_ROLES`` = (left hip, left knee, right hip, right knee).

    """

    trunk_mass: float = 20.0  # [kg]
    trunk_inertia: float = 1.6  # [kg m^2]
    thigh_length: float = 0.25  # [m]
    shank_length: float = 0.25  # [m]
    thigh_mass: float = 0.45  # [kg] per leg
    shank_mass: float = 0.45  # [kg] per leg
    leg_count: int = 2
    foot_radius: float = 0.02  # [m]
    com_height: float = 0.4  # [m] above the ground
    hip_torque_limit: float = 20.0  # [N m] total over the hips
    knee_torque_limit: float = 50.0  # [N m] per knee joint
    gravity: float = 9.81  # [m/s^2]
    joint_names: tuple = JOINT_ROLES

    def __post_init__(self):
        for f in fields(self):
            if f.name in ('joint_names', 'leg_count'):
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidRobotModel(
                    f'{f.name} must be a number, got {value!r}')
            if not math.isfinite(value) or value <= 0.0:
                raise InvalidRobotModel(
                    f'{f.name} must be finite and > 0, got {value!r}')
            object.__setattr__(self, f.name, float(value))
        count = self.leg_count
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise InvalidRobotModel(f'leg_count must be an integer >= 1, got {count!r}')
        names = self.joint_names
        if isinstance(names, str) or not hasattr(names, '__iter__'):
            raise InvalidRobotModel(f'joint_names must be a sequence of 4 names, got {names!r}')
        names = tuple(names)
        if len(names) != len(JOINT_ROLES):
            raise InvalidRobotModel(
                f'joint_names must name exactly the 4 roles {JOINT_ROLES}, got {names!r}')
        for name in names:
            if not isinstance(name, str) or not name.strip():
                raise InvalidRobotModel(
                    f'joint_names entries must be non-empty strings, got {name!r}')
        if len(set(names)) != len(names):
            raise InvalidRobotModel(f'joint_names must be unique, got {names!r}')
        object.__setattr__(self, 'joint_names', names)
        leg_length = self.thigh_length + self.shank_length
        if self.com_height - self.foot_radius >= leg_length:
            raise InvalidRobotModel(
                f'com_height {self.com_height!r} is out of reach of the legs '
                f'(thigh + shank + foot radius = {leg_length + self.foot_radius!r})')

    # Derived quantities -------------------------------------------------------
    # Cached (the instance is frozen; cached_property writes its own __dict__, not a
    # field): the control path reads them every tick.

    @cached_property
    def leg_mass(self) -> float:
        """Mass of one leg (thigh + shank) [kg]."""
        return self.thigh_mass + self.shank_mass

    @cached_property
    def total_mass(self) -> float:
        """Whole-robot mass: trunk and all legs [kg]."""
        return self.trunk_mass + self.leg_count * self.leg_mass

    @cached_property
    def hip_joint_limit(self) -> float:
        """Effort limit of each hip joint [N m]: the total split over the legs."""
        return self.hip_torque_limit / self.leg_count

    def lipfm_params(self):
        """
        Return the LIPFM parameters of this robot (docs/paper_notes.md).

        mass = whole robot, com_height = z0, inertia = trunk pitch inertia,
        tau_max = total hip torque limit.

        Returns
        -------
        hip_reflex.model.lipfm.LipfmParams

        """
        from hip_reflex.model.lipfm import LipfmParams
        return LipfmParams(mass=self.total_mass, com_height=self.com_height,
                           inertia=self.trunk_inertia, tau_max=self.hip_torque_limit,
                           gravity=self.gravity)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], ignore_unknown: bool = False) -> 'RobotModel':
        """
        Build a model from a mapping of parameter names to values.

        Meant for ROS parameters: keys are the attribute names; missing keys
        keep their defaults; integers are accepted for floats; ``joint_names``
        may be any sequence of four strings.

        Parameters
        ----------
        values : Mapping[str, Any]
            Parameter values by attribute name.
        ignore_unknown : bool
            If False (default), an unknown key raises; if True it is skipped.

        Raises
        ------
        InvalidRobotModel
            On an unknown key (unless ignored) or an invalid value; the message
            names the parameter.

        """
        known = {f.name for f in fields(cls)}
        kwargs = {}
        for key, value in values.items():
            if key not in known:
                if ignore_unknown:
                    continue
                raise InvalidRobotModel(
                    f'unknown robot-model parameter {key!r} (known: {sorted(known)})')
            if key == 'joint_names' and not isinstance(value, str):
                try:
                    value = tuple(value)
                except TypeError:
                    pass
            kwargs[key] = value
        return cls(**kwargs)
