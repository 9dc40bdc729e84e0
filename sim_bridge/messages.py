"""
Conversions between the plant's observation dataclasses and ROS messages.

Everything here is a pure function of its arguments (message objects are
built, nothing is published), so it is testable without DDS. The plant's
types (:mod:`sim_bridge.plant`) are only read through their attributes.

Frames follow ``docs/conventions.md``: world is REP-103 (x forward, z up),
trunk pitch ``theta`` is a rotation about +y, the IMU sits at the trunk CoM
aligned with the trunk.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Odometry
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

NANOSECONDS_PER_SECOND = 1_000_000_000


class MessageConversionError(ValueError):
    """An observation or disturbance could not be converted; names the bad value."""


def stamp_from_nanoseconds(time_ns: int) -> Time:
    """Return a ``builtin_interfaces/Time`` for ``time_ns`` nanoseconds (>= 0)."""
    if int(time_ns) != time_ns or time_ns < 0:
        raise MessageConversionError(f'time_ns must be an integer >= 0, got {time_ns!r}')
    sec, nanosec = divmod(int(time_ns), NANOSECONDS_PER_SECOND)
    return Time(sec=sec, nanosec=nanosec)


def seconds_to_nanoseconds(time_s: float) -> int:
    """Round a time in seconds (finite, >= 0) to integer nanoseconds."""
    if not math.isfinite(time_s) or time_s < 0.0:
        raise MessageConversionError(f'time must be finite and >= 0 s, got {time_s!r}')
    return int(round(time_s * NANOSECONDS_PER_SECOND))


def clock_message(stamp: Time) -> Clock:
    """Return the ``rosgraph_msgs/Clock`` for a stamp."""
    return Clock(clock=stamp)


def joint_state_message(joints, stamp: Time, names: Optional[Sequence[str]] = None,
                        out: Optional[JointState] = None) -> JointState:
    """
    Convert a ``JointReading`` into ``sensor_msgs/JointState``.

    Parameters
    ----------
    joints : JointReading
        ``position`` [rad], ``velocity`` [rad/s], ``effort`` [N m] (the
        measured spring torque of the SEA), one entry per joint.
    stamp : builtin_interfaces.msg.Time
        Simulation time of the reading.
    names : sequence of str, optional
        Joint names to publish (default: ``joints.names``); must have one
        entry per joint.
    out : sensor_msgs.msg.JointState, optional
        A message to fill in place and return (the bridge reuses one per topic:
        building a message costs more than filling it).

    Returns
    -------
    sensor_msgs.msg.JointState

    Raises
    ------
    MessageConversionError
        If the arrays and names disagree in length.

    """
    names = list(joints.names if names is None else names)
    position = _floats(joints.position, 'position')
    velocity = _floats(joints.velocity, 'velocity')
    effort = _floats(joints.effort, 'effort')
    for label, values in (('position', position), ('velocity', velocity), ('effort', effort)):
        if len(values) != len(names):
            raise MessageConversionError(
                f'joint {label} has {len(values)} values for {len(names)} names {names!r}')
    msg = JointState() if out is None else out
    msg.header.stamp = stamp
    if list(msg.name) != names:
        msg.name = names
    msg.position = position
    msg.velocity = velocity
    msg.effort = effort
    return msg


def covariance_diagonal(variance: float) -> list:
    """
    Return a row-major 3x3 covariance for ``sensor_msgs/Imu``.

    ``variance`` >= 0 gives ``diag(variance, variance, variance)``; a negative
    value means "no estimate of this quantity" and gives ``-1`` in element 0,
    as the message definition asks.
    """
    if not math.isfinite(variance):
        raise MessageConversionError(f'variance must be finite, got {variance!r}')
    if variance < 0.0:
        return [-1.0] + [0.0] * 8
    return [float(variance), 0.0, 0.0, 0.0, float(variance), 0.0, 0.0, 0.0, float(variance)]


@dataclass(frozen=True)
class ImuVariances:
    """
    Diagonal variances reported in ``sensor_msgs/Imu`` (negative = unknown).

    Attributes
    ----------
    orientation : float
        [rad^2] per axis.
    angular_velocity : float
        [(rad/s)^2] per axis.
    linear_acceleration : float
        [(m/s^2)^2] per axis.

    """

    orientation: float = 0.0
    angular_velocity: float = 0.0
    linear_acceleration: float = 0.0


def imu_message(imu, stamp: Time, frame_id: str,
                variances: ImuVariances = ImuVariances(),
                out: Optional[Imu] = None) -> Imu:
    """
    Convert an ``ImuReading`` into ``sensor_msgs/Imu``.

    Parameters
    ----------
    imu : ImuReading
        ``orientation_xyzw`` (trunk to world), ``angular_velocity_body``
        [rad/s] and ``linear_acceleration_body`` [m/s^2] (specific force, +g
        up at rest), both in the trunk (IMU) frame.
    stamp : builtin_interfaces.msg.Time
        Simulation time of the reading.
    frame_id : str
        The IMU frame (``imu_link`` by default in the bridge).
    variances : ImuVariances
        Diagonal covariances to report.
    out : sensor_msgs.msg.Imu, optional
        A message to fill in place and return.

    Returns
    -------
    sensor_msgs.msg.Imu

    Raises
    ------
    MessageConversionError
        If a vector has the wrong length or a non-finite value, or the
        quaternion is not of unit length.

    """
    quat = _vector(imu.orientation_xyzw, 4, 'orientation_xyzw')
    norm = math.sqrt(sum(v * v for v in quat))
    if abs(norm - 1.0) > 1e-6:
        raise MessageConversionError(
            f'orientation_xyzw {quat!r} is not a unit quaternion (norm {norm})')
    omega = _vector(imu.angular_velocity_body, 3, 'angular_velocity_body')
    accel = _vector(imu.linear_acceleration_body, 3, 'linear_acceleration_body')
    msg = Imu() if out is None else out
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    o.x, o.y, o.z, o.w = quat
    w.x, w.y, w.z = omega
    a.x, a.y, a.z = accel
    msg.orientation_covariance = covariance_diagonal(variances.orientation)
    msg.angular_velocity_covariance = covariance_diagonal(variances.angular_velocity)
    msg.linear_acceleration_covariance = covariance_diagonal(variances.linear_acceleration)
    return msg


def pitch_quaternion(theta: float) -> Quaternion:
    """
    Return the quaternion of a rotation by ``theta`` [rad] about +y.

    ``q = (x, y, z, w) = (0, sin(theta/2), 0, cos(theta/2))``.
    """
    return Quaternion(x=0.0, y=math.sin(0.5 * theta), z=0.0, w=math.cos(0.5 * theta))


def ground_truth_message(truth, stamp: Time, frame_id: str = 'world',
                         child_frame_id: str = 'com',
                         out: Optional[Odometry] = None) -> Odometry:
    """
    Convert a ``GroundTruth`` into ``nav_msgs/Odometry``.

    ``pose.position`` is the whole-robot CoM in the world frame [m],
    ``pose.orientation`` the trunk pitch as a rotation about +y,
    ``twist.linear`` the CoM velocity [m/s] and ``twist.angular.y`` the pitch
    rate [rad/s]. Note: nav_msgs/Odometry documents the twist in the child
    frame; here it is expressed in the *world* frame (``frame_id``), because
    the evaluation reads the horizontal CoM velocity x_dot directly. For the
    pitch rate both frames agree (planar motion about y). The covariances are
    zero: this is the simulator's exact state. ``out`` is an optional message
    to fill in place and return.

    Raises
    ------
    MessageConversionError
        If a vector has the wrong length or a value is not finite.

    """
    position = _vector(truth.com_position_world, 3, 'com_position_world')
    velocity = _vector(truth.com_velocity_world, 3, 'com_velocity_world')
    theta = _scalar(truth.trunk_pitch, 'trunk_pitch')
    theta_dot = _scalar(truth.trunk_pitch_rate, 'trunk_pitch_rate')
    msg = Odometry() if out is None else out
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    p, q, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
    p.x, p.y, p.z = position
    q.x, q.y, q.z, q.w = 0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta)
    v.x, v.y, v.z = velocity
    msg.twist.twist.angular.y = theta_dot
    return msg


def vector3_values(vector, name: str) -> np.ndarray:
    """
    Return a ``geometry_msgs/Vector3`` as an array, rejecting non-finite values.

    Raises
    ------
    MessageConversionError
        If a component is NaN or infinite; the message names it.

    """
    values = np.array([vector.x, vector.y, vector.z], dtype=float)
    for axis, value in zip('xyz', values):
        if not math.isfinite(value):
            raise MessageConversionError(f'{name}.{axis} = {float(value)} is not finite')
    return values


def _floats(values, name: str) -> list:
    try:
        return [float(v) for v in (values.tolist() if hasattr(values, 'tolist') else values)]
    except (TypeError, ValueError) as exc:
        raise MessageConversionError(f'{name} is not a sequence of numbers: {exc}') from exc


def _vector(values, size: int, name: str) -> list:
    out = _floats(values, name)
    if len(out) != size:
        raise MessageConversionError(f'{name} must have {size} values, got {len(out)}')
    if not all(map(math.isfinite, out)):
        raise MessageConversionError(f'{name} {out!r} has non-finite values')
    return out


def _scalar(value, name: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise MessageConversionError(f'{name} = {value} is not finite')
    return value


def diagnostic_status(name: str, level: bytes, message: str, values: dict,
                      hardware_id: str = '') -> DiagnosticStatus:
    """
    Build a ``diagnostic_msgs/DiagnosticStatus`` with string key-values.

    Parameters
    ----------
    name : str
        Status name (``'sim_bridge: commands'``).
    level : bytes
        ``DiagnosticStatus.OK``, ``WARN``, ``ERROR`` or ``STALE``.
    message : str
        One-line summary.
    values : dict
        Key-values; floats are written with 6 significant digits, None as
        ``'none'``.
    hardware_id : str
        Hardware identifier.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticStatus

    """
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=_format_value(v)) for k, v in values.items()]
    return status


def diagnostic_array(stamp: Time, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """Wrap statuses into a ``diagnostic_msgs/DiagnosticArray``."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg


def _format_value(value) -> str:
    if value is None:
        return 'none'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


@dataclass(frozen=True)
class BridgeHealth:
    """
    What the bridge reports on ``/diagnostics`` (plain values, no ROS).

    Attributes
    ----------
    mode : str
        ``'realtime'`` or ``'lockstep'``.
    real_time_factor : float or None
        Achieved simulated seconds per wall second since the last report.
    target_real_time_factor : float
        Pacing target in realtime mode.
    sim_time : float
        Simulation time [s].
    command : CommandStatus
        Snapshot of :class:`sim_bridge.command_filter.CommandFilter`.
    command_timeout : float
        [s] (simulation time).
    rejected_since_last_report : int
        Commands rejected since the previous report.
    fallen : bool
        The plant's fall detector.
    com_height : float
        Whole-robot CoM height [m].
    trunk_pitch : float
        [rad].
    lockstep_timeouts : int
        Steps taken because no command arrived within ``lockstep_timeout``.
    dropped_steps : int
        Realtime steps dropped because the process fell behind.
    rejected_disturbances : int
        /push and impulse messages rejected since start.
    last_disturbance_rejection : str
        Reason of the latest one ('' if none).
    runaways : int
        Simulation blow-ups (non-finite or runaway state) caught and reset.
    last_runaway : str
        What the latest one was ('' if none).

    """

    mode: str
    real_time_factor: Optional[float]
    target_real_time_factor: float
    sim_time: float
    command: object
    command_timeout: float
    rejected_since_last_report: int
    fallen: bool
    com_height: float
    trunk_pitch: float
    lockstep_timeouts: int = 0
    dropped_steps: int = 0
    rejected_disturbances: int = 0
    last_disturbance_rejection: str = ''
    runaways: int = 0
    last_runaway: str = ''


#: Realtime mode warns below this fraction of the target real-time factor.
SLOW_FRACTION = 0.9


def bridge_statuses(health: BridgeHealth, hardware_id: str = 'pybullet_sea_biped') -> list:
    """
    Return the bridge's diagnostic statuses: simulation, commands, robot.

    Levels: *simulation* WARN in realtime mode when the achieved real-time
    factor is below ``SLOW_FRACTION`` of the target; *commands* ERROR when
    commands were rejected since the last report, else WARN when the efforts
    are zero because no command arrived or the last one timed out, else OK;
    *robot* ERROR when fallen, else OK; *simulation* ERROR when a runaway
    (a numerical blow-up, reset to standing) has been caught.
    """
    rtf = health.real_time_factor
    slow = (health.mode == 'realtime' and rtf is not None
            and rtf < SLOW_FRACTION * health.target_real_time_factor)
    rtf_text = 'n/a' if rtf is None else f'{rtf:.3g}'
    if health.runaways:
        sim_level = DiagnosticStatus.ERROR
        sim_text = (f'simulation runaway caught {health.runaways} time(s), robot reset: '
                    f'{health.last_runaway}')
    else:
        sim_level = DiagnosticStatus.WARN if slow else DiagnosticStatus.OK
        sim_text = (f'{health.mode}, real-time factor {rtf_text}'
                    + (' (slower than the target)' if slow else ''))
    simulation = diagnostic_status(
        'sim_bridge: simulation', sim_level, sim_text,
        {'mode': health.mode, 'real_time_factor': rtf,
         'target_real_time_factor': health.target_real_time_factor,
         'sim_time': health.sim_time, 'lockstep_timeouts': health.lockstep_timeouts,
         'dropped_steps': health.dropped_steps,
         'rejected_disturbances': health.rejected_disturbances,
         'last_disturbance_rejection': health.last_disturbance_rejection or 'none',
         'runaways': health.runaways, 'last_runaway': health.last_runaway or 'none'},
        hardware_id)

    cmd = health.command
    if health.rejected_since_last_report > 0:
        level = DiagnosticStatus.ERROR
        text = (f'rejected {health.rejected_since_last_report} command(s): '
                f'{cmd.last_rejection}')
    elif not cmd.received:
        level, text = DiagnosticStatus.WARN, 'no command received: efforts zero'
    elif cmd.timed_out:
        level = DiagnosticStatus.WARN
        text = (f'command timed out ({cmd.command_age:.3g} s > '
                f'{health.command_timeout:.3g} s): efforts zero')
    else:
        level, text = DiagnosticStatus.OK, f'holding command (age {cmd.command_age:.3g} s)'
    commands = diagnostic_status(
        'sim_bridge: commands', level, text,
        {'command_age': cmd.command_age, 'command_timeout': health.command_timeout,
         'timed_out': cmd.timed_out, 'received': cmd.received,
         'accepted_commands': cmd.accepted_count, 'rejected_commands': cmd.rejected_count,
         'last_rejection': cmd.last_rejection or 'none',
         'efforts': ' '.join(f'{e:.4g}' for e in cmd.efforts)},
        hardware_id)

    robot = diagnostic_status(
        'sim_bridge: robot',
        DiagnosticStatus.ERROR if health.fallen else DiagnosticStatus.OK,
        'fallen' if health.fallen else 'standing',
        {'fallen': health.fallen, 'com_height': health.com_height,
         'trunk_pitch': health.trunk_pitch},
        hardware_id)
    return [simulation, commands, robot]
