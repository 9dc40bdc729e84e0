"""
Episode runner of the end-to-end tests (no tests of its own).

``run_episode`` starts the simulator as a subprocess (``sim_bridge`` in
lockstep: it steps once a command arrived; a process of its own so that it
runs on the other core) and, in this process on ONE executor, the composed
reflex (``ReflexNode``) and a recorder; it lets the reflex hold the robot
standing, then sets the scenario as the bridge's reset perturbation (its
parameter service) and calls ``/sim_bridge/reset``:
the robot is in the pushed state at once.  ``use_sim_time``
puts the reflex on the bridge's ``/clock`` (it costs a callback per step and
node, so only some episodes use it).  It records, over
DDS, the effort commands, the disturbance, the plan and the ground truth, and
from the reflex in-process its per-tick log (stamp, commander, efforts).

Everything is bounded in simulated and in wall-clock time.
"""

from dataclasses import dataclass, field
import math
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time
from typing import List, Optional

from hip_reflex.eval.recovery import settled_since
from hip_reflex.nodes.layouts import DISTURBANCE_LABELS
from hip_reflex.nodes.reflex_node import ReflexNode
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sim_bridge.config import FALL_COM_HEIGHT, FALL_PITCH_LIMIT
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: The paper's section 5 scenarios (reset perturbations of the bridge).
SCENARIOS = {
    'STB': {'initial_x': 0.005, 'initial_x_dot': 0.2},
    'ATB': {'initial_theta': 0.75},
    'UTB': {'initial_x': 0.005, 'initial_x_dot': 0.2, 'initial_theta_dot': 0.5},
    # A small push, S0 = 0.06 m/s <= 0.15 Phi (Phi = 0.463 m/s): must be recovered.
    'small': {'initial_x_dot': 0.06},
}
#: The Table 1 case and primitive kind code each scenario must be classified as.
EXPECTED_CLASS = {'STB': (2, 1), 'ATB': (1, 2), 'UTB': (1, 3), 'small': (2, 1)}


@dataclass
class Episode:
    """What one episode recorded."""

    name: str
    controller: str  # primitive_generator's controller parameter
    reset_stamp: float = math.nan  # [s] sim time of the pushed state
    truth: List[tuple] = field(default_factory=list)  # (t, x_rel_foot, x_dot, theta, rate, z)
    commands: List[list] = field(default_factory=list)
    disturbances: List[dict] = field(default_factory=list)
    plans: List[JointTrajectory] = field(default_factory=list)
    ticks: List[tuple] = field(default_factory=list)  # (stamp, commander, efforts)
    fell: bool = False
    recovery_time: Optional[float] = None  # [s] from the push
    violations: int = 0
    sent: int = 0  # commands sent by the reflex (in-process counters)
    wall_time: float = 0.0  # [s]
    config: object = None  # the generator's GeneratorConfig (robot model, LIPFM, rate)
    clock_now: float = math.nan  # [s] reflex_node's ROS clock at the end

    @property
    def recovered(self) -> bool:
        """Return whether the ground truth met the recovered test and the robot stood."""
        return not self.fell and self.recovery_time is not None

    def row(self) -> str:
        """Return a table row."""
        controller = {'lqr': 'LQR alone', 'open_loop': 'open-loop primitive + LQR',
                      'closed_loop': 'closed-loop reflex (default)'}.get(
                          self.controller, self.controller)
        d = self.disturbances[0] if self.disturbances else {}
        case = int(d.get('case [1-8]', 0))
        outcome = 'recovered' if self.recovered else ('FELL' if self.fell else 'not settled')
        rec = f'{self.recovery_time:.3f}' if self.recovery_time is not None else '-'
        peak = max((abs(r[3]) for r in self.truth), default=math.nan)
        return (f'| {self.name} | {controller} | {case} | {d.get("S0 [m/s]", math.nan):.4f} | '
                f'{outcome} | {rec} | {peak:.3f} | {self.wall_time:.1f} |')


TABLE_HEADER = ('| scenario | controller | case | S0 [m/s] | outcome | recovery [s] | '
                'peak abs(theta) [rad] | wall [s] |\n|---|---|---|---|---|---|---|---|')


#: |theta| [rad] counted as a fall: the simulated biped's own fall pitch (1.4 rad;
#: the closed-loop pitch guard and the tuned LQR both hold the UTB trunk at ~1.30 rad).
FALL_PITCH = FALL_PITCH_LIMIT


def evaluate(episode: Episode, omega: float, fall_pitch: float = FALL_PITCH) -> None:
    """Fill ``fell`` and ``recovery_time`` from the ground truth (the project's recovery test)."""
    if not episode.truth:
        return
    t, x, x_dot, theta, rate, z = np.asarray(episode.truth, dtype=float).T
    episode.fell = bool(np.any((np.abs(theta) > fall_pitch) | (z < FALL_COM_HEIGHT)))
    if episode.fell:
        return
    since = settled_since(t, omega * x + x_dot, theta, rate)
    if since is not None:
        episode.recovery_time = since - episode.reset_stamp


def bridge_command(*ros_args):
    """Return the command line of ``sim_bridge`` from the copy of the package under test."""
    import sim_bridge
    root = str(Path(sim_bridge.__file__).resolve().parents[1])
    code = (f'import sys; sys.path.insert(0, {root!r}); '
            'from sim_bridge.node import main; sys.exit(main())')
    return [sys.executable, '-c', code, '--ros-args', *ros_args]


def stop_graph(executor, nodes, bridge, log) -> None:
    """Destroy the in-process nodes, end the bridge subprocess (by its pid), close its log."""
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()
    bridge.terminate()
    try:
        bridge.wait(timeout=10)
    except subprocess.TimeoutExpired:
        bridge.kill()
        bridge.wait(timeout=10)
    log.close()


def set_remote(node, spin_until, target, values):
    """Set double parameters of another node through its set_parameters service."""
    client = node.create_client(SetParameters, f'/{target}/set_parameters')
    assert spin_until(client.service_is_ready, 20.0), f'no /{target}/set_parameters'
    request = SetParameters.Request(parameters=[
        ParameterMsg(name=k, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                  double_value=float(v)))
        for k, v in values.items()])
    future = client.call_async(request)
    assert spin_until(future.done, 10.0)
    results = future.result().results
    assert all(r.successful for r in results), [r.reason for r in results]
    node.destroy_client(client)


def run_episode(name: str, controller: str = 'closed_loop', duration: float = 3.0,
                wall_limit: float = 40.0, settle: float = 0.1, use_sim_time: bool = False,
                **reflex_overrides) -> Episode:
    """Run one scenario through the graph; return the record (rclpy must be initialised)."""
    episode = Episode(name, controller)
    started = time.monotonic()
    log = tempfile.TemporaryFile(mode='w+')
    # lockstep_timeout: a step without a command only if the reflex is silent for 0.5 s
    # (wall): a loaded machine must not change the closed loop.
    bridge = subprocess.Popen(bridge_command('-p', 'mode:=lockstep',
                                             '-p', 'lockstep_timeout:=0.5'),
                              stdout=log, stderr=subprocess.STDOUT, text=True)
    # The sensor timeout is on the wall clock; a lockstep simulation has no real-time
    # meaning, and on a loaded shared machine a 0.5 s pause happens: a STALE safe
    # command would then change the closed loop.  5 s only catches a dead bridge.
    overrides = {'use_sim_time': use_sim_time, 'controller': controller,
                 'sensor_timeout': 5.0}
    overrides.update(reflex_overrides)
    reflex = ReflexNode(parameter_overrides=[Parameter(k, value=v)
                                             for k, v in overrides.items()])
    recorder = rclpy.create_node('e2e_recorder')
    state = {'recording': False}
    raw_truth = []

    def on_truth(msg: Odometry):
        if state['recording']:
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            q = msg.pose.pose.orientation
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            raw_truth.append((t, p.x, v.x, 2.0 * math.atan2(q.y, q.w),
                              msg.twist.twist.angular.y, p.z))
            if not math.isnan(episode.reset_stamp) and t >= episode.reset_stamp:
                episode.truth.append(raw_truth[-1])

    def on_disturbance(msg):
        if state['recording']:
            episode.disturbances.append(dict(zip(DISTURBANCE_LABELS, msg.data)))

    def on_command(msg):
        if state['recording']:
            episode.commands.append(list(msg.data))

    recorder.create_subscription(Odometry, '/sim_bridge/ground_truth', on_truth, RELIABLE)
    recorder.create_subscription(Float64MultiArray, '/disturbance_classifier/disturbance',
                                 on_disturbance, RELIABLE)
    recorder.create_subscription(Float64MultiArray, '/effort_controller/commands',
                                 on_command, RELIABLE)
    recorder.create_subscription(JointTrajectory, '/primitive_generator/plan',
                                 lambda m: state['recording'] and episode.plans.append(m),
                                 LATCHED)
    reset = recorder.create_client(Trigger, '/sim_bridge/reset')
    executor = SingleThreadedExecutor()
    nodes = [recorder] + reflex.nodes()
    for node in nodes:
        executor.add_node(node)

    def spin_until(predicate, limit):
        deadline = time.monotonic() + limit
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        return predicate()

    try:
        # Standing under the reflex first (also lets discovery finish).
        # The one-off outputs must be matched before the push, or they are lost.
        ticked = spin_until(lambda: bridge.poll() is not None or (
            reflex.sensor_input.ticks > settle * 1000
            and reflex.classifier.disturbance_subscribers() >= 1
            and reflex.generator.command.subscribers() >= 2
            and reflex.lqr.command.subscribers() >= 2), wall_limit / 2)
        if not ticked or bridge.poll() is not None:
            log.seek(0)
            raise AssertionError(f'the reflex never ticked; sim_bridge said:\n{log.read()}')
        set_remote(recorder, spin_until, 'sim_bridge', SCENARIOS[name])
        assert spin_until(reset.service_is_ready, 10.0)
        # Lockstep has one message in flight (a state or a command): stop it, or the
        # command of a pre-reset state would be applied to the reset state and every
        # later command one step late.  Pause, let the bridge wait for the command of
        # its last state, answer only states after it, then reset.
        reflex.ignore_ticks_until(math.inf)
        spin_until(lambda: False, 0.05)
        reflex.ignore_ticks_until(reflex.sensor_input.estimator.last_joint_stamp)
        reflex.tick_log = []
        sent_before = reflex.generator.command.sent + reflex.lqr.command.sent
        state['recording'] = True
        future = reset.call_async(Trigger.Request())
        assert spin_until(future.done, 10.0) and future.result().success
        # 'reset to standing at t = <sim time> s ...': the pushed state's stamp.
        episode.reset_stamp = float(re.search(r'at t = ([0-9.]+) s',
                                              future.result().message).group(1)) - 5e-4
        episode.truth = [r for r in raw_truth if r[0] >= episode.reset_stamp]

        def done():
            if not episode.truth:
                return False
            last = episode.truth[-1]
            return last[0] - episode.reset_stamp >= duration or abs(last[3]) > FALL_PITCH
        spin_until(done, wall_limit)
        ticks, reflex.tick_log = reflex.tick_log, None  # stop logging ticks ...
        episode.sent = reflex.generator.command.sent + reflex.lqr.command.sent - sent_before
        spin_until(lambda: False, 0.2)  # ... and let their commands arrive
        state['recording'] = False
        episode.ticks = [t for t in ticks if t[0] >= episode.reset_stamp]
        episode.sent -= len(ticks) - len(episode.ticks)
        episode.violations = reflex.commands_per_tick_violations
        # x relative to the foot: the foot stays where the reset put it (no slip at
        # mu = 0.8); the pushed state has CoM - foot = initial_x.
        episode.truth = [r for r in episode.truth if r[0] - episode.reset_stamp <= duration]
        fall = next((i for i, r in enumerate(episode.truth) if abs(r[3]) > FALL_PITCH),
                    None)
        if fall is not None:  # the episode ended there; drop what came while draining
            episode.truth = episode.truth[:fall + 1]
        foot_x = episode.truth[0][1] - SCENARIOS[name].get('initial_x', 0.0)
        episode.truth = [(t, x - foot_x, x_dot, theta, rate, z)
                         for t, x, x_dot, theta, rate, z in episode.truth]
        evaluate(episode, reflex.classifier.config.shared.lipfm.omega)
        episode.config = reflex.generator.config
        episode.clock_now = reflex.get_clock().now().nanoseconds * 1e-9
    finally:
        episode.wall_time = time.monotonic() - started
        stop_graph(executor, nodes, bridge, log)
    return episode
