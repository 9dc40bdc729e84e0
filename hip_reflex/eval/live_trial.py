"""
A push trial the way a user runs one: installed executables, standing, then pushed.

:func:`run_trial` starts ``sim_bridge`` and ``reflex_node`` from the colcon
install exactly as ``ros2 launch hip_reflex sim_push_recovery.launch.py``
does (each its own process, with ``config/sim.yaml`` and
``config/reflex.yaml`` of the installed share directory, the reflex on the
simulator's ``/clock``), in ``realtime`` (the default, paced by the wall
clock) or ``lockstep`` mode.  An observer in this process subscribes to the
ground truth, the foot position, the effort commands, the push report and
``/diagnostics``.  Once the reflex has held the robot for ``stand`` seconds
of simulated time, the observer pushes it while it runs: an impulse on
``/sim_bridge/impulse`` or a wrench on ``/push``.  It records ``after``
seconds, ends both processes with SIGINT (by their process ids), and reads
their exit codes and logs: the reflex's final command and a clean exit are
part of the result.

Recovery is judged on the simulator's ground truth with
:func:`hip_reflex.eval.evaluation.recovery_time` (the one recovery criterion):
``|S| < 0.01 m/s``, ``|theta| < 0.01 rad``, ``|theta_dot| < 0.05 rad/s``
from then on, ``S = omega x + x_dot`` with ``x`` the CoM relative to the
foot and ``omega`` of the reflex's LIPFM model.

Everything is bounded in wall-clock time.  ROS traffic stays on this machine
when the caller's environment says so (``ROS_AUTOMATIC_DISCOVERY_RANGE``,
``ROS_DOMAIN_ID``: the Makefile sets both).
"""

from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import tempfile
import time
from typing import Dict, List, Optional, Sequence, Tuple

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.eval.evaluation import recovery_time
from hip_reflex.eval.installed import config_file, executable, installed_prefix  # noqa: F401

#: |trunk pitch| [rad] and CoM height [m] counted as a fall (the simulator's).
FALL_PITCH = 1.4
FALL_COM_HEIGHT = 0.2


@dataclass(frozen=True)
class Push:
    """
    One push on a running robot.

    Attributes
    ----------
    kind : str
        ``'impulse'`` (``/sim_bridge/impulse``: instantaneous velocity change)
        or ``'wrench'`` (``/push``: force and torque on the trunk for the
        simulator's ``push_duration``).
    delta_x_dot : float
        Impulse: change of the trunk's forward velocity [m/s].
    delta_theta_dot : float
        Impulse: change of the trunk pitch rate [rad/s].
    force_x : float
        Wrench: forward force [N] (world frame).
    torque_y : float
        Wrench: pitch torque [N m] (world frame).

    """

    kind: str = 'impulse'
    delta_x_dot: float = 0.0  # [m/s]
    delta_theta_dot: float = 0.0  # [rad/s]
    force_x: float = 0.0  # [N]
    torque_y: float = 0.0  # [N m]

    def __post_init__(self):
        if self.kind not in ('impulse', 'wrench'):
            raise ValueError(f"Push.kind must be 'impulse' or 'wrench', got {self.kind!r}")
        for name in ('delta_x_dot', 'delta_theta_dot', 'force_x', 'torque_y'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'Push.{name} must be finite, got {getattr(self, name)!r}')

    def label(self) -> str:
        """Return a short description."""
        if self.kind == 'impulse':
            return f'impulse (dx_dot {self.delta_x_dot:g} m/s, dtheta_dot ' \
                   f'{self.delta_theta_dot:g} rad/s)'
        return f'wrench (F_x {self.force_x:g} N, tau_y {self.torque_y:g} N m)'


def _paper_pushes():
    """Return the paper's pushes (section 5) on a standing robot, as impulses and wrenches."""
    from hip_reflex.model.robot_model import RobotModel
    from sim_bridge.bridge_config import BridgeConfig
    # A wrench held for the simulator's push_duration T changes the CoM velocity by about
    # F T / M (M: trunk and legs) and the pitch rate by tau T / J (J: the identified
    # effective inertia, the legs swinging along).
    mass, duration = RobotModel().total_mass, BridgeConfig().push_duration
    return {'STB': Push('impulse', 0.2, 0.0), 'UTB': Push('impulse', 0.2, 0.5),
            'trunk': Push('impulse', 0.0, 1.0),
            'STB wrench': Push('wrench', force_x=0.2 * mass / duration),
            'trunk wrench': Push('wrench', torque_y=1.0 * IDENTIFIED.inertia / duration)}


#: The paper's STB and UTB pushes (0.2 m/s; 0.5 rad/s) and a trunk push of 1 rad/s as
#: impulses, and the STB and trunk pushes as wrenches of the simulator's push_duration.
PAPER_PUSHES: Dict[str, Push] = _paper_pushes()


@dataclass
class TrialResult:
    """What one trial measured (times in simulated seconds unless named ``wall``)."""

    push: Push
    mode: str
    controller: str
    push_stamp: float = math.nan  # [s] sim time the simulator applied the push
    recovery_time: Optional[float] = None  # [s] from the push; None: not recovered
    fell: bool = False
    peak_pitch: float = math.nan  # [rad] |theta| after the push
    max_speed: float = 0.0  # [m/s] largest |CoM velocity| seen (the whole launch)
    max_height: float = 0.0  # [m] highest CoM seen (the whole launch)
    truth: List[Tuple[float, float, float, float, float, float]] = field(default_factory=list)
    commands: List[Tuple[float, Tuple[float, ...]]] = field(default_factory=list)
    diagnostics: Dict[str, List[Tuple[int, str, Dict[str, str]]]] = field(default_factory=dict)
    final_command: Optional[Tuple[float, ...]] = None  # the last command after SIGINT
    exit_codes: Dict[str, Optional[int]] = field(default_factory=dict)
    tracebacks: Dict[str, int] = field(default_factory=dict)
    logs: Dict[str, str] = field(default_factory=dict)
    cpu_percent: Dict[str, float] = field(default_factory=dict)  # per process, this push
    wall_time: float = 0.0  # [s]

    @property
    def recovered(self) -> bool:
        """Return whether the robot recovered and did not fall."""
        return not self.fell and self.recovery_time is not None

    @property
    def clean_exit(self) -> bool:
        """Return whether both processes exited with 0 and printed no traceback."""
        return (all(code == 0 for code in self.exit_codes.values())
                and not any(self.tracebacks.values()))

    def count(self, node: str, key: str) -> float:
        """Return the last value of diagnostic ``key`` reported by ``node`` (NaN if none)."""
        for _, _, values in reversed(self.diagnostics.get(node, [])):
            if key in values:
                try:
                    return float(values[key])
                except ValueError:
                    return math.nan
        return math.nan

    def messages(self, node: str) -> List[str]:
        """Return the distinct status messages ``node`` reported, in order."""
        seen = []
        for _, message, _ in self.diagnostics.get(node, []):
            if message not in seen:
                seen.append(message)
        return seen


def _ros_args(params: Dict[str, object]) -> List[str]:
    args = []
    for name, value in params.items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, float):
            text = repr(value)
        else:
            text = str(value)
        args += ['-p', f'{name}:={text}']
    return args


def launch_commands(mode: str, controller: str, reflex_params: Dict[str, object],
                    sim_params: Dict[str, object]) -> Dict[str, List[str]]:
    """Return the command lines of the launch file's two processes."""
    sim = [executable('sim_bridge'), '--ros-args', '--params-file', config_file('sim.yaml'),
           *_ros_args({'mode': mode, **sim_params})]
    reflex = [executable('reflex_node'), '--ros-args', '--params-file',
              config_file('reflex.yaml'),
              *_ros_args({'use_sim_time': True, 'primitive_generator.controller': controller,
                          **reflex_params})]
    return {'sim_bridge': sim, 'reflex_node': reflex}


class _Observer:
    """The observer node (its own rclpy context) with what it recorded."""

    def __init__(self):
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.experimental import EventsExecutor
        from std_msgs.msg import Float64MultiArray
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('live_trial_observer', context=self.context)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.truth = []  # (t, com x, x_dot, theta, theta_dot, com z)
        self.foot_x = {}  # sim time -> foot x (the most recent few)
        self.last_foot_x = math.nan
        self.commands = []  # (wall, efforts)
        self.diagnostics = {}
        self.max_speed = 0.0
        self.max_height = 0.0
        self.node.create_subscription(Odometry, '/sim_bridge/ground_truth', self._on_truth,
                                      reliable)
        self.node.create_subscription(PointStamped, '/sim_bridge/foot', self._on_foot,
                                      reliable)
        self.node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                                      self._on_command, reliable)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      reliable)
        self.impulse_pub = self.node.create_publisher(TwistStamped, '/sim_bridge/impulse',
                                                      reliable)
        self.push_pub = self.node.create_publisher(WrenchStamped, '/push', reliable)
        self._twist, self._wrench = TwistStamped, WrenchStamped
        # The C++ EventsExecutor: recording 1 kHz ground truth on a Python wait-set
        # executor would take a core of its own from the two processes under test.
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_truth(self, msg) -> None:
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        q = msg.pose.pose.orientation
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        x_rel = p.x - self.last_foot_x
        self.truth.append((t, x_rel, v.x, 2.0 * math.atan2(q.y, q.w), msg.twist.twist.angular.y,
                           p.z))
        speed = math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z)
        self.max_speed = max(self.max_speed, speed) if math.isfinite(speed) else math.inf
        self.max_height = max(self.max_height, p.z) if math.isfinite(p.z) else math.inf

    def _on_foot(self, msg) -> None:
        self.last_foot_x = msg.point.x

    def _on_command(self, msg) -> None:
        self.commands.append((time.monotonic(), tuple(msg.data)))

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            name = status.name.split(':')[0].strip()
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics.setdefault(name, []).append(
                (int.from_bytes(status.level, 'little') if isinstance(status.level, bytes)
                 else int(status.level), status.message, values))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate, limit: float) -> bool:
        end = time.monotonic() + limit
        while not predicate() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def send(self, push: Push) -> None:
        if push.kind == 'impulse':
            msg = self._twist()
            msg.twist.linear.x = float(push.delta_x_dot)
            msg.twist.angular.y = float(push.delta_theta_dot)
            self.impulse_pub.publish(msg)
        else:
            msg = self._wrench()
            msg.header.frame_id = 'world'
            msg.wrench.force.x = float(push.force_x)
            msg.wrench.torque.y = float(push.torque_y)
            self.push_pub.publish(msg)

    def reset_simulator(self, limit: float) -> None:
        """Call ``/sim_bridge/reset`` (after a fall) and wait for the answer."""
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, '/sim_bridge/reset')
        try:
            if self.spin_until(client.service_is_ready, limit):
                future = client.call_async(Trigger.Request())
                self.spin_until(future.done, limit)
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU time [s] of a process (``/proc/<pid>/stat``; 0 if gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return 0.0


def _stop(proc: subprocess.Popen, timeout: float = 10.0) -> Optional[int]:
    """SIGINT the process (by its id), wait; SIGKILL if it does not end. Return its code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout)
        return None


def run_trial(push: Push, **options) -> TrialResult:
    """
    Run one push in a fresh launch (:func:`run_session` with one push).

    Keyword arguments are those of :func:`run_session`.
    """
    return run_session([push], **options)[0]


def run_session(pushes: Sequence[Push], mode: str = 'realtime',
                controller: str = 'closed_loop', stand: float = 3.0, after: float = 4.0,
                wall_limit: Optional[float] = None,
                reflex_params: Optional[Dict[str, object]] = None,
                sim_params: Optional[Dict[str, object]] = None,
                omega: float = IDENTIFIED.omega, hold: float = 0.5,
                on_ground: float = 0.0) -> List[TrialResult]:
    """
    Push a running robot several times in one launch; return a result per push.

    Before each push the robot stands for ``stand`` seconds (after the last
    push's record, or after the reset that follows a fall: the observer then
    calls ``/sim_bridge/reset`` as a user would).  Each result carries the
    ground truth of its own push; the processes' exit codes, tracebacks, logs,
    diagnostics and the reflex's final command are those of the whole launch
    (the same objects in every result).

    Parameters
    ----------
    pushes : sequence of Push
        The pushes, in order; at least one.
    mode : str
        ``'realtime'`` or ``'lockstep'`` (the simulator's ``mode``).
    controller : str
        ``primitive_generator.controller`` of the reflex (``'closed_loop'``,
        ``'lqr'``, ...).
    stand : float
        Simulated time [s] the reflex holds the robot before each push, >= 0.
    after : float
        Simulated time [s] recorded after each push, > ``hold``.
    wall_limit : float, optional
        Wall-clock bound [s] of the whole session (default: 30 s plus 4 times
        the simulated time).
    reflex_params, sim_params : dict, optional
        Extra ``-p name:=value`` for ``reflex_node`` (node-qualified names such
        as ``primitive_generator.enabled`` work as ``--ros-args -p``) and for
        ``sim_bridge``.
    omega : float
        ``omega`` [1/s] of ``S = omega x + x_dot`` in the recovery test.
    hold : float
        The recovery test must hold for this long at the end [s].
    on_ground : float
        After a fall, the robot lies on the ground (the reflex running) for
        this long [s of sim time] before the reset.

    Raises
    ------
    ValueError
        If an argument is out of range.
    RuntimeError
        If a process exits early or the reflex never commands.

    """
    pushes = list(pushes)
    if not pushes or not all(isinstance(p, Push) for p in pushes):
        raise ValueError(f'pushes must be a non-empty sequence of Push, got {pushes!r}')
    if mode not in ('realtime', 'lockstep'):
        raise ValueError(f"mode must be 'realtime' or 'lockstep', got {mode!r}")
    if wall_limit is None:
        wall_limit = 30.0 + 4.0 * len(pushes) * (stand + after + on_ground)
    if not (stand >= 0.0 and after > hold > 0.0 and wall_limit > 0.0):
        raise ValueError(f'need stand >= 0, after > hold > 0, wall_limit > 0; got stand '
                         f'{stand!r}, after {after!r}, hold {hold!r}, wall {wall_limit!r}')
    results = [TrialResult(push=p, mode=mode, controller=controller) for p in pushes]
    shared = results[0]
    started = time.monotonic()
    deadline = started + wall_limit
    commands = launch_commands(mode, controller, dict(reflex_params or {}),
                               dict(sim_params or {}))
    logs = {name: tempfile.TemporaryFile(mode='w+') for name in commands}
    procs = {}
    windows = []  # (sent at [s sim], end of record [s sim]) per push
    cpu_shares = []  # per push: {process: CPU share [% of a core] from push to record end}
    observer = _Observer()
    try:
        for name, argv in commands.items():
            procs[name] = subprocess.Popen(argv, stdout=logs[name], stderr=subprocess.STDOUT,
                                           text=True)

        def alive():
            return all(p.poll() is None for p in procs.values())

        def sim_now():
            return observer.truth[-1][0] if observer.truth else -math.inf

        def left():
            return max(1.0, deadline - time.monotonic())

        # Running: commands flow and the foot is known.
        if not observer.spin_until(lambda: not alive() or (
                len(observer.commands) > 50 and math.isfinite(observer.last_foot_x)),
                left()) or not alive():
            raise RuntimeError('the reflex never commanded the simulator' + _log_tail(logs))
        for push in pushes:
            stand_until = sim_now() + stand
            observer.spin_until(lambda: not alive() or sim_now() >= stand_until, left())
            if not alive():
                raise RuntimeError('a process ended while standing' + _log_tail(logs))
            cpu_before = {n: cpu_seconds(p.pid) for n, p in procs.items()}
            wall_before = time.monotonic()
            observer.send(push)
            sent_at = sim_now()
            observer.spin_until(lambda: not alive() or sim_now() >= sent_at + after
                                or (observer.truth and abs(observer.truth[-1][3]) > FALL_PITCH
                                    and sim_now() >= sent_at + 0.5), left())
            windows.append((sent_at, sim_now()))
            wall = max(time.monotonic() - wall_before, 1e-9)
            cpu_shares.append({n: 100.0 * (cpu_seconds(p.pid) - cpu_before[n]) / wall
                               for n, p in procs.items()})
            last = observer.truth[-1]
            if abs(last[3]) > FALL_PITCH or last[5] < FALL_COM_HEIGHT:
                lying_until = sim_now() + on_ground
                observer.spin_until(lambda: not alive() or sim_now() >= lying_until, left())
                observer.reset_simulator(left())
                reset_at = sim_now()
                observer.spin_until(lambda: sim_now() > reset_at + 0.05, left())
        before_stop = len(observer.commands)
        # The user's Ctrl-C: the reflex first, so that its final command is seen.
        shared.exit_codes['reflex_node'] = _stop(procs['reflex_node'])
        observer.spin_for(0.3)
        if len(observer.commands) > before_stop:
            shared.final_command = observer.commands[-1][1]
        shared.exit_codes['sim_bridge'] = _stop(procs['sim_bridge'])
    finally:
        for name, proc in procs.items():
            if name not in shared.exit_codes:
                shared.exit_codes[name] = _stop(proc)
        for name, log in logs.items():
            log.seek(0)
            shared.logs[name] = log.read()
            log.close()
            shared.tracebacks[name] = shared.logs[name].count('Traceback')
        shared.wall_time = time.monotonic() - started
        observer.close()
    stamps = _push_stamps(shared.logs.get('sim_bridge', ''))
    truth = [r for r in observer.truth if math.isfinite(r[1])]
    for k, result in enumerate(results):
        result.exit_codes, result.tracebacks, result.logs = \
            shared.exit_codes, shared.tracebacks, shared.logs
        result.final_command, result.wall_time = shared.final_command, shared.wall_time
        result.diagnostics = observer.diagnostics
        result.max_speed, result.max_height = observer.max_speed, observer.max_height
        result.commands = observer.commands
        if k < len(cpu_shares):
            result.cpu_percent = cpu_shares[k]
        if k < len(windows) and k < len(stamps):
            result.push_stamp = stamps[k]
            end = windows[k][1]
            result.truth = [r for r in truth if result.push_stamp - 0.5 <= r[0] <= end]
        _evaluate(result, omega, hold)
    return results


def _push_stamps(log: str) -> List[float]:
    """Return the sim times the simulator logged for pushes ('... at t = 3.456 s'), in order."""
    return [float(t) for t in re.findall(r'\]: (?:impulse|push): .* at t = ([0-9.]+) s', log)]


def _evaluate(result: TrialResult, omega: float, hold: float) -> None:
    import numpy as np
    rows = [r for r in result.truth if r[0] >= result.push_stamp - 1e-9]
    if not rows or not math.isfinite(result.push_stamp):
        result.fell = True
        return
    arr = np.asarray(rows, dtype=float)
    result.peak_pitch = float(np.max(np.abs(arr[:, 3])))
    result.fell = bool(np.any(np.abs(arr[:, 3]) > FALL_PITCH)
                       or np.any(arr[:, 5] < FALL_COM_HEIGHT))
    if result.fell:
        return
    settled = recovery_time(arr[:, 0], arr[:, 1:5], omega, hold=hold)
    result.recovery_time = None if settled is None else settled - result.push_stamp


def _log_tail(logs) -> str:
    text = []
    for name, log in logs.items():
        log.flush()
        log.seek(0)
        text.append(f'\n--- {name}:\n' + '\n'.join(log.read().splitlines()[-15:]))
    return ''.join(text)


def summarize(results: Sequence[TrialResult]) -> Dict[str, object]:
    """Return counts and the median recovery time of a list of trials."""
    import statistics
    times = [r.recovery_time for r in results if r.recovered]
    return {'trials': len(results), 'recovered': sum(r.recovered for r in results),
            'fell': sum(r.fell for r in results),
            'median_recovery_s': statistics.median(times) if times else None,
            'clean_exits': sum(r.clean_exit for r in results)}
