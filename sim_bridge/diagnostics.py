"""
The bridge's ``/diagnostics``: its health as plain values and as diagnostic statuses.

:class:`BridgeHealth` is what the node reports (no ROS); :func:`bridge_statuses`
turns it into the simulation, commands and robot statuses with their levels.
"""

from dataclasses import dataclass
from typing import Optional, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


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


class HealthCounters:
    """
    What the bridge counts between and across its reports, and the report built from it.

    Disturbance messages rejected and simulation runaways caught since start
    (with the latest reason of each), and the rejected-command count at the
    last report (the report gives the ones since).
    """

    def __init__(self):
        self.rejected_disturbances = 0
        self.last_disturbance_rejection = ''
        self.runaways = 0  # simulation blow-ups caught (and reset)
        self.last_runaway = ''
        self._rejected_at_last_report = 0

    def disturbance_rejected(self, reason: str) -> None:
        """Count a rejected /push or impulse message."""
        self.rejected_disturbances += 1
        self.last_disturbance_rejection = reason

    def runaway_caught(self, description: str) -> None:
        """Count a simulation runaway (reset to standing)."""
        self.runaways += 1
        self.last_runaway = description

    def health(self, config, sim_time: float, command, real_time_factor: Optional[float],
               truth, lockstep_timeouts: int, dropped_steps: int) -> BridgeHealth:
        """
        Return the :class:`BridgeHealth` to report now, and start a new report period.

        ``config`` is the bridge's :class:`~sim_bridge.bridge_config.BridgeConfig`,
        ``command`` the command filter's status, ``truth`` the plant's latest
        ``GroundTruth``.
        """
        health = BridgeHealth(
            mode=config.mode,
            real_time_factor=real_time_factor,
            target_real_time_factor=config.real_time_factor,
            sim_time=sim_time,
            command=command,
            command_timeout=config.command_timeout,
            rejected_since_last_report=command.rejected_count - self._rejected_at_last_report,
            fallen=bool(truth.fallen),
            com_height=float(truth.com_position_world[2]),
            trunk_pitch=float(truth.trunk_pitch),
            lockstep_timeouts=lockstep_timeouts,
            dropped_steps=dropped_steps,
            rejected_disturbances=self.rejected_disturbances,
            last_disturbance_rejection=self.last_disturbance_rejection,
            runaways=self.runaways, last_runaway=self.last_runaway)
        self._rejected_at_last_report = command.rejected_count
        return health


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
