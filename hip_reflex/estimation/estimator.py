"""
LIPFM state from joint and IMU samples (docs/estimation.md, docs/conventions.md).

ROS-free: the node converts ``sensor_msgs/JointState`` into
:class:`JointSample` and ``sensor_msgs/Imu`` into :class:`ImuSample` and
feeds them to :class:`Estimator`.  The estimate combines the latest accepted
sample of each stream:

* trunk pitch ``theta`` and its rate ``theta_dot`` from the IMU quaternion
  and gyro, independent of the heading (yaw) and of roll, through the IMU's
  mounting (:mod:`hip_reflex.estimation.imu_frame`: ``theta = atan2(-R[2, 0],
  sqrt(R[2, 1]^2 + R[2, 2]^2))``, ``theta_dot = omega_y cos(roll) - omega_z
  sin(roll)``); the sample's ``frame_id`` is checked against the configured
  IMU frame;
* ``x, x_dot, z, z_dot``: the whole-robot CoM relative to the stance foot from
  :mod:`hip_reflex.model.leg_kinematics`, with hip and knee angles and rates
  averaged over the two legs (they move alike); ``z`` is above the ground.
  ``x_dot`` is the CoM's world horizontal velocity: with ``rolling_foot``
  (default) the foot sphere rolls without slipping, its centre moves at
  ``r phi2_dot``, and ``x_dot = d(x)/dt + r phi2_dot``.  That is the velocity
  of Newton's law in the LIPFM (``M x_ddot = F_x``) and of the simulator's
  ground truth; on the simulated robot it cut the x_dot error during a push
  from 8e-3 to 4e-4 m/s rms.

Every sample is validated; a rejected sample is counted under one reason of
:data:`REJECT_REASONS` and never changes the estimate.  The update calls do
not raise on bad data (only on a wrong argument type).  The samples and the
estimate are in :mod:`hip_reflex.estimation.samples`, the reasons and the
value checks in :mod:`hip_reflex.estimation.sample_checks` (both importable
from here too).
"""

from dataclasses import dataclass
import math
from typing import Dict, Optional, Tuple

from hip_reflex.estimation.imu_frame import trunk_pitch_and_rate
from hip_reflex.estimation.sample_checks import (_all_finite, _floats, _Reject, _stamp,
                                                 REJECT_REASONS)
from hip_reflex.estimation.samples import EstimatedState, ImuSample, JointSample
from hip_reflex.model.leg_kinematics import com_state
from hip_reflex.model.robot_model import RobotModel


@dataclass(frozen=True)
class EstimatorConfig:
    """
    Validation settings of :class:`Estimator`.

    Attributes
    ----------
    quaternion_tolerance : float
        Largest accepted ``| |q| - 1 |`` [-].
    future_tolerance : float or None
        A sample stamped later than ``now + future_tolerance`` [s] is rejected
        (only when the update is given ``now``); None disables the check.
    max_abs_position : float
        Largest plausible |joint angle| [rad].
    max_abs_rate : float
        Largest plausible |joint rate| and |gyro rate| [rad/s].
    rolling_foot : bool
        Add the rolling foot's centre velocity to ``x_dot`` (see module docstring).
    imu_frame_id : str or None
        The IMU's frame: a sample with another ``frame_id`` is rejected
        (``wrong_frame``); None or ``''``: not checked.
    imu_mounting : tuple of 4 float or None
        Unit quaternion ``(x, y, z, w)`` of the IMU frame in the trunk frame
        (:func:`hip_reflex.estimation.imu_frame.mounting_quaternion`); None:
        the IMU frame is the trunk frame.

    """

    quaternion_tolerance: float = 0.01
    future_tolerance: Optional[float] = 0.5
    max_abs_position: float = 100.0
    max_abs_rate: float = 1000.0
    rolling_foot: bool = True
    imu_frame_id: Optional[str] = None
    imu_mounting: Optional[Tuple[float, float, float, float]] = None

    def __post_init__(self):
        for name in ('quaternion_tolerance', 'max_abs_position', 'max_abs_rate'):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value <= 0.0):
                raise ValueError(f'EstimatorConfig.{name} must be finite and > 0, got {value!r}')
        if not isinstance(self.rolling_foot, bool):
            raise ValueError(
                f'EstimatorConfig.rolling_foot must be a bool, got {self.rolling_foot!r}')
        tol = self.future_tolerance
        if tol is not None and (isinstance(tol, bool) or not isinstance(tol, (int, float))
                                or not math.isfinite(tol) or tol < 0.0):
            raise ValueError(
                f'EstimatorConfig.future_tolerance must be None or finite >= 0, got {tol!r}')
        if self.imu_frame_id is not None and not isinstance(self.imu_frame_id, str):
            raise ValueError(
                f'EstimatorConfig.imu_frame_id must be a str or None, got {self.imu_frame_id!r}')
        mount = self.imu_mounting
        if mount is not None:
            if (len(mount) != 4 or not all(isinstance(v, float) and math.isfinite(v)
                                           for v in mount)
                    or abs(math.sqrt(sum(v * v for v in mount)) - 1.0) > 1e-9):
                raise ValueError('EstimatorConfig.imu_mounting must be a unit quaternion of 4 '
                                 f'finite floats (x, y, z, w), got {mount!r}')


class Estimator:
    """
    Fuse joint and IMU samples into an :class:`EstimatedState`.

    Parameters
    ----------
    model : RobotModel
        The robot (link lengths, masses, joint names in role order).
    config : EstimatorConfig
        Validation settings.

    Notes
    -----
    After a backwards clock jump (simulation reset) call :meth:`reset`, or
    every later sample is rejected as ``stale_stamp``.

    """

    def __init__(self, model: RobotModel, config: EstimatorConfig = EstimatorConfig()):
        if not isinstance(model, RobotModel):
            raise TypeError(f'model must be a RobotModel, got {model!r}')
        if not isinstance(config, EstimatorConfig):
            raise TypeError(f'config must be an EstimatorConfig, got {config!r}')
        self._model = model
        self._config = config
        self._roles = model.joint_names  # (left hip, left knee, right hip, right knee)
        self._counts = dict.fromkeys(REJECT_REASONS, 0)
        self._accepted_joints = 0
        self._accepted_imu = 0
        self._names_cache = None
        self._index_cache = None
        #: Reason (of :data:`REJECT_REASONS`) the last update was rejected for; None if
        #: it was accepted (or before the first update).
        self.last_rejection: Optional[str] = None
        self.reset()

    # Public API -----------------------------------------------------------------

    def reset(self):
        """Forget all samples (the counters are kept)."""
        self._joints = None  # (stamp, q_hip, q_knee, qd_hip, qd_knee)
        self._imu = None  # (stamp, theta, theta_dot)
        self._state = None
        self._state_outdated = False  # a sample came in since _state was combined

    @property
    def state(self) -> Optional[EstimatedState]:
        """
        Return the latest estimate, or None until both streams have an accepted sample.

        Combined on demand: a tick reads it once per joint + IMU pair, so the
        leg kinematics run once per tick, not once per sample.
        """
        if self._state_outdated:
            self._state_outdated = False
            try:
                self._state = self._combine(self._joints, self._imu)
            except _Reject as rejection:  # finite, bounded inputs: cannot happen in practice
                self._counts[rejection.reason] += 1
                self._state = None
        return self._state

    @property
    def config(self) -> EstimatorConfig:
        """Return the validation settings (and the IMU's frame and mounting)."""
        return self._config

    @property
    def last_joint_stamp(self) -> Optional[float]:
        """Stamp of the last accepted joint sample [s], or None."""
        return None if self._joints is None else self._joints[0]

    @property
    def last_imu_stamp(self) -> Optional[float]:
        """Stamp of the last accepted IMU sample [s], or None."""
        return None if self._imu is None else self._imu[0]

    def rejection_counts(self) -> Dict[str, int]:
        """Return a copy of the rejection counters by reason (all reasons present)."""
        return dict(self._counts)

    @property
    def rejected(self) -> int:
        """Total number of rejected samples."""
        return sum(self._counts.values())

    @property
    def accepted_joints(self) -> int:
        """Return the number of accepted joint samples."""
        return self._accepted_joints

    @property
    def accepted_imu(self) -> int:
        """Return the number of accepted IMU samples."""
        return self._accepted_imu

    def update_joints(self, sample: JointSample, now: Optional[float] = None) -> bool:
        """
        Take a joint sample; return True if accepted, False if rejected (and counted).

        Parameters
        ----------
        sample : JointSample
            The joint sample.
        now : float, optional
            Current time [s] for the future-stamp check.

        Raises
        ------
        TypeError
            If ``sample`` is not a :class:`JointSample`.

        """
        if not isinstance(sample, JointSample):
            raise TypeError(f'update_joints expects a JointSample, got {type(sample).__name__}')
        try:
            joints = self._parse_joints(sample)
            self._check_time(joints[0], self._joints, now)
        except _Reject as rejection:
            self._counts[rejection.reason] += 1
            self.last_rejection = rejection.reason
            return False
        self.last_rejection = None
        self._joints = joints
        self._state_outdated = True
        self._accepted_joints += 1
        return True

    def update_imu(self, sample: ImuSample, now: Optional[float] = None) -> bool:
        """
        Take an IMU sample; return True if accepted, False if rejected (and counted).

        Parameters
        ----------
        sample : ImuSample
            The IMU sample.
        now : float, optional
            Current time [s] for the future-stamp check.

        Raises
        ------
        TypeError
            If ``sample`` is not an :class:`ImuSample`.

        """
        if not isinstance(sample, ImuSample):
            raise TypeError(f'update_imu expects an ImuSample, got {type(sample).__name__}')
        try:
            imu = self._parse_imu(sample)
            self._check_time(imu[0], self._imu, now)
        except _Reject as rejection:
            self._counts[rejection.reason] += 1
            self.last_rejection = rejection.reason
            return False
        self.last_rejection = None
        self._imu = imu
        self._state_outdated = True
        self._accepted_imu += 1
        return True

    # Internals ------------------------------------------------------------------

    def _indices(self, names):
        """Return the indices of the model's four joints in ``names``, or raise _Reject."""
        if names == self._names_cache:
            return self._index_cache
        index = {}
        duplicated = set()
        for i, name in enumerate(names):
            if not isinstance(name, str):
                raise _Reject('malformed')
            if name in index:
                duplicated.add(name)
            else:
                index[name] = i
        found = []
        for role_name in self._roles:
            if role_name not in index:
                raise _Reject('missing_joint')
            if role_name in duplicated:
                raise _Reject('duplicate_joint')
            found.append(index[role_name])
        self._names_cache = names
        self._index_cache = tuple(found)
        return self._index_cache

    def _parse_joints(self, sample):
        stamp = _stamp(sample.stamp)
        names = sample.names
        if isinstance(names, (str, bytes)):
            raise _Reject('malformed')
        try:
            names = tuple(names)
        except TypeError:
            raise _Reject('malformed') from None
        count = len(names)
        position = _floats(sample.position)
        velocity = _floats(sample.velocity)
        effort = _floats(sample.effort)
        if len(position) != count or len(velocity) != count or len(effort) not in (0, count):
            raise _Reject('length_mismatch')
        i_lh, i_lk, i_rh, i_rk = self._indices(names)
        used_q = (position[i_lh], position[i_lk], position[i_rh], position[i_rk])
        used_qd = (velocity[i_lh], velocity[i_lk], velocity[i_rh], velocity[i_rk])
        # A sum is finite exactly when its terms are (an overflow near 1e308 is caught by
        # the range check): one isfinite instead of eight, on every sample.
        if not math.isfinite(sum(used_q) + sum(used_qd)) and not _all_finite(used_q + used_qd):
            raise _Reject('non_finite')
        if max(map(abs, used_q)) > self._config.max_abs_position \
                or max(map(abs, used_qd)) > self._config.max_abs_rate:
            raise _Reject('out_of_range')
        return (stamp, 0.5 * (used_q[0] + used_q[2]), 0.5 * (used_q[1] + used_q[3]),
                0.5 * (used_qd[0] + used_qd[2]), 0.5 * (used_qd[1] + used_qd[3]))

    def _parse_imu(self, sample):
        stamp = _stamp(sample.stamp)
        qx, qy, qz, qw = _floats(sample.orientation_xyzw, 4)
        rates = _floats(sample.angular_velocity, 3)
        accel = _floats(sample.linear_acceleration, 3)
        values = (qx, qy, qz, qw) + rates + accel
        if not math.isfinite(sum(values)) and not _all_finite(values):
            raise _Reject('non_finite')
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if not norm > 0.0 or abs(norm - 1.0) > self._config.quaternion_tolerance:
            raise _Reject('bad_quaternion')
        if max(map(abs, rates)) > self._config.max_abs_rate:
            raise _Reject('out_of_range')
        expected = self._config.imu_frame_id
        if expected and sample.frame_id is not None and sample.frame_id != expected:
            raise _Reject('wrong_frame')
        # Any heading, small roll, the IMU's mounting (hip_reflex.estimation.imu_frame).
        theta, theta_dot = trunk_pitch_and_rate((qx, qy, qz, qw), rates,
                                                self._config.imu_mounting)
        return stamp, theta, theta_dot

    def _check_time(self, stamp, last, now):
        if last is not None and stamp < last[0]:
            raise _Reject('stale_stamp')
        tol = self._config.future_tolerance
        if now is not None and tol is not None and stamp > now + tol:
            raise _Reject('future_stamp')

    def _combine(self, joints, imu):
        if joints is None or imu is None:
            return None
        j_stamp, q_hip, q_knee, qd_hip, qd_knee = joints
        i_stamp, theta, theta_dot = imu
        com = com_state(self._model, theta, theta_dot, q_hip, q_knee, qd_hip, qd_knee,
                        self._config.rolling_foot)
        z = com.z + self._model.foot_radius
        if not math.isfinite(sum(com)) and not _all_finite(com):
            raise _Reject('non_finite')
        return EstimatedState(
            stamp=j_stamp if j_stamp > i_stamp else i_stamp,
            x=com.x, x_dot=com.x_dot, theta=theta, theta_dot=theta_dot, z=z, z_dot=com.z_dot,
            q_hip=q_hip, q_knee=q_knee, joint_stamp=j_stamp, imu_stamp=i_stamp)
