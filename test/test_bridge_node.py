"""
The sim_bridge node with real rclpy and DDS (in-process, separate executor thread).

Each test starts a bridge and a probe node (recorder and trivial lockstep
controller) in one rclpy context of this module, spins them in a background
thread, and stops and destroys them afterwards. ROS_DOMAIN_ID comes from the
environment. Waits are bounded; there are no timing assertions.
"""

import math
from pathlib import Path
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Log
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, qos_profile_sensor_data, QoSProfile,
                       ReliabilityPolicy)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from sim_bridge.config import SimConfig
from sim_bridge.node import SimBridgeNode
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

pytestmark = [pytest.mark.ros, pytest.mark.sim]

REPO = Path(__file__).resolve().parents[1]
MS = 1_000_000  # [ns]
RECORD_QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
CLOCK_RECORD_QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT)


def ns(stamp):
    """Return a builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.fixture(scope='module')
def context():
    """One rclpy context for the module, shut down at the end."""
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


class Harness:
    """A bridge plus a probe node spinning in a background thread."""

    def __init__(self, context, **params):
        self.context = context
        self.probe = Node('bridge_test_probe', context=context)
        self.joint_states, self.imus, self.clocks = [], [], []
        self.truths, self.diagnostics, self.logs = [], [], []
        self.replies_left = 0
        self.answered = -1  # stamp [ns] of the newest state answered
        self.command = [0.0] * 4
        self.commands_sent = 0
        p = self.probe
        p.create_subscription(JointState, '/joint_states', self._on_joint_state, RECORD_QOS)
        p.create_subscription(Imu, '/imu/data', self.imus.append, RECORD_QOS)
        p.create_subscription(Clock, '/clock', self.clocks.append, CLOCK_RECORD_QOS)
        p.create_subscription(Odometry, '/sim_bridge/ground_truth', self.truths.append,
                              RECORD_QOS)
        p.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append,
                              RECORD_QOS)
        p.create_subscription(Log, '/rosout', self.logs.append, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE))
        # A subscriber like the reflex's (sensor-data QoS, best effort) must match too.
        # The lockstep replies come from the reliable subscription above: a best-effort
        # sample dropped on a loaded machine would stall the test for lockstep_timeout.
        self.sensor_data_count = 0
        p.create_subscription(JointState, '/joint_states', self._count_sensor_data,
                              qos_profile_sensor_data)
        self.command_pub = p.create_publisher(Float64MultiArray, '/effort_controller/commands',
                                              10)
        self.push_pub = p.create_publisher(WrenchStamped, '/push', 10)
        self.impulse_pub = p.create_publisher(TwistStamped, '/sim_bridge/impulse', 10)
        self.reset_client = p.create_client(Trigger, '/sim_bridge/reset')
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.bridge = SimBridgeNode(context=context, parameter_overrides=overrides)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.probe)
        self.executor.add_node(self.bridge)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        assert self.wait_for(lambda: (self.command_pub.get_subscription_count() >= 1
                                      and self.bridge._joint_pub.get_subscription_count() >= 2
                                      and self.bridge._truth_pub.get_subscription_count() >= 1
                                      and self.impulse_pub.get_subscription_count() >= 1
                                      and self.push_pub.get_subscription_count() >= 1),
                             10.0), 'discovery did not complete'

    def _spin(self):
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.01)

    def _count_sensor_data(self, _msg):
        self.sensor_data_count += 1

    def _on_joint_state(self, msg):
        self.joint_states.append(msg)
        self._reply(msg)

    def _reply(self, msg):
        # Answer each new state once; states from before the current run are stale.
        stamp = ns(msg.header.stamp)
        if self.replies_left > 0 and stamp > self.answered:
            self.answered = stamp
            self.replies_left -= 1
            self.send(self.command)

    def send(self, data):
        """Publish one effort command."""
        self.commands_sent += 1
        self.command_pub.publish(Float64MultiArray(data=[float(v) for v in data]))

    @staticmethod
    def wait_for(predicate, timeout):
        """Poll ``predicate`` until true or ``timeout`` s passed; return its last value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.005)
        return bool(predicate())

    def run_ticks(self, count, timeout=20.0):
        """
        Let the controller answer ``count`` states; wait for the resulting states.

        Returns the states published by these ``count`` steps.
        """
        start = round(self.bridge.sim_time * 1e9)  # the bridge waits: its time is settled

        def new_states():
            return [m for m in list(self.joint_states) if ns(m.header.stamp) > start]
        self.answered = start
        self.replies_left = count - 1
        self.send(self.command)   # answers the state already published
        assert self.wait_for(lambda: len(new_states()) >= count, timeout), \
            f'got {len(new_states())} new joint states, expected {count}'
        self.replies_left = 0
        return new_states()

    def truth_at(self, stamp, timeout=5.0):
        """Wait for the ground truth with this stamp (Time or ns) and return it."""
        stamp_ns = stamp if isinstance(stamp, int) else ns(stamp)
        found = []

        def check():
            found[:] = [m for m in list(self.truths) if ns(m.header.stamp) == stamp_ns]
            return bool(found)
        assert self.wait_for(check, timeout), f'no ground truth at {stamp_ns} ns'
        return found[0]

    def wait_log(self, text, timeout=5.0):
        """Wait for a /rosout line from the bridge containing ``text``."""
        return self.wait_for(lambda: any(text in m.msg for m in list(self.logs)
                                         if m.name == 'sim_bridge'), timeout)

    def commands_status(self, predicate=lambda s, v: True, timeout=5.0):
        """Wait for a 'sim_bridge: commands' status matching ``predicate``; return it."""
        found = []

        def check():
            for array in list(self.diagnostics):
                for status in array.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if status.name == 'sim_bridge: commands' and predicate(status, values):
                        found.append((status, values))
                        return True
            return False
        assert self.wait_for(check, timeout), 'no matching diagnostics'
        return found[0]

    def close(self):
        """Stop spinning and destroy both nodes."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.bridge.destroy_node()
        self.probe.destroy_node()


@pytest.fixture
def harness(context):
    """Return a factory of harnesses that are closed after the test."""
    made = []

    def make(**params):
        h = Harness(context, **params)
        made.append(h)
        return h
    yield make
    for h in made:
        h.close()


def test_lockstep_publishes_every_topic_once_per_command(harness):
    h = harness(mode='lockstep', lockstep_timeout=5.0, clock_period_steps=1)
    h.command = list(h.bridge.observation.joints.effort)  # hold the standing efforts
    ticks = 100
    timeouts = h.bridge._gate.timeout_count
    states = h.run_ticks(ticks)
    time.sleep(0.2)  # would reveal extra, unrequested steps
    assert h.bridge._gate.timeout_count == timeouts
    first = ns(states[0].header.stamp)
    stamps = [ns(m.header.stamp) for m in h.joint_states if ns(m.header.stamp) >= first]
    assert len(stamps) == ticks == h.commands_sent
    assert stamps == [first + k * MS for k in range(ticks)]  # one per command, 1 ms apart

    def stamps_of(messages, get=lambda m: m.header.stamp):
        return [ns(get(m)) for m in list(messages) if ns(get(m)) >= first]
    assert h.wait_for(lambda: len(stamps_of(h.imus)) >= ticks
                      and len(stamps_of(h.truths)) >= ticks, 5.0)
    assert stamps_of(h.imus) == stamps
    assert stamps_of(h.truths) == stamps
    assert h.wait_for(lambda: len(stamps_of(h.clocks, lambda m: m.clock)) >= ticks, 2.0)
    assert stamps_of(h.clocks, lambda m: m.clock) == stamps
    assert h.wait_for(lambda: h.sensor_data_count > 0, 2.0)  # best effort matched
    js = h.joint_states[-1]
    assert js.name == ['left_hip', 'left_knee', 'right_hip', 'right_knee']
    assert len(js.position) == len(js.velocity) == len(js.effort) == 4
    assert h.imus[-1].header.frame_id == 'imu_link'
    assert h.truths[-1].header.frame_id == 'world' and h.truths[-1].child_frame_id == 'com'
    # Standing still: the CoM is near its standing height.
    assert h.truths[-1].pose.pose.position.z == pytest.approx(
        SimConfig().com_height, abs=0.01)


def test_clock_is_published_every_clock_period_steps(harness):
    h = harness(mode='lockstep', lockstep_timeout=5.0)  # default: every 10 steps
    h.command = list(h.bridge.observation.joints.effort)
    states = h.run_ticks(40)
    first, last = ns(states[0].header.stamp), ns(states[-1].header.stamp)
    assert h.wait_for(lambda: any(ns(m.clock) >= last - 10 * MS for m in list(h.clocks)),
                      2.0)
    clocks = [ns(m.clock) for m in list(h.clocks) if first <= ns(m.clock) <= last]
    assert len(clocks) in (3, 4, 5)
    assert all(b - a == 10 * MS for a, b in zip(clocks, clocks[1:])), clocks


def test_lockstep_control_period_of_several_steps(harness):
    h = harness(mode='lockstep', lockstep_timeout=5.0, control_period_steps=5)
    h.command = list(h.bridge.observation.joints.effort)
    states = h.run_ticks(20)
    stamps = [ns(m.header.stamp) for m in states]
    assert stamps == [stamps[0] + 5 * k * MS for k in range(20)]
    assert round(h.bridge.sim_time * 1e9) == stamps[-1]


def test_realtime_mode_publishes_on_the_physics_grid(harness):
    h = harness(mode='realtime', diagnostics_period=0.1)
    assert h.wait_for(lambda: len(h.joint_states) >= 200, 20.0)
    stamps = [ns(m.header.stamp) for m in h.joint_states[:200]]
    steps = [(b - a) / MS for a, b in zip(stamps, stamps[1:])]
    # On the 1 ms grid and increasing. A catch-up burst (the process fell behind) can
    # overrun the KEEP_LAST 10 writer history before the acknowledgements come back,
    # so an occasional sample may be missing; most are consecutive.
    assert all(step >= 1 and step == int(step) for step in steps), steps
    assert sorted(steps)[len(steps) // 2] == 1, steps
    assert h.wait_for(lambda: any(
        s.name == 'sim_bridge: simulation'
        and {kv.key: kv.value for kv in s.values}['mode'] == 'realtime'
        for a in list(h.diagnostics) for s in a.status), 5.0)


def _pitch(odometry):
    q = odometry.pose.pose.orientation
    return 2.0 * math.atan2(q.y, q.w)


@pytest.mark.parametrize('hold', [True, False])
def test_realtime_holds_the_robot_at_its_start_until_the_first_command(harness, hold):
    """A trunk CoM 3 cm fore tips at once under zero hip torque; held, it waits for a command."""
    h = harness(mode='realtime', hold_until_command=hold, **{'robot.trunk_com_offset_x': 0.03})
    assert h.wait_for(lambda: len(h.truths) >= 300, 20.0)
    early = list(h.truths)[:300]
    stamps = [ns(m.header.stamp) for m in early]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] >= 250 * MS  # time runs
    tipped = max(abs(_pitch(m)) for m in early)
    if not hold:
        assert tipped > 0.01
        return
    assert tipped < 1e-6  # on the gantry: the start state, again
    effort = list(h.bridge.observation.joints.effort)  # the knees' preload, hips 0
    released = len(h.truths)
    for _ in range(400):  # zero hip torque from now on: the payload tips the trunk
        h.send(effort)
        time.sleep(0.002)
    assert h.wait_for(lambda: len(h.truths) > released + 300, 20.0)
    assert max(abs(_pitch(m)) for m in list(h.truths)[released:]) > 0.01


def _settle(h):
    """Return the last published ground truth (the lockstep bridge waits for a command)."""
    return h.truth_at(round(h.bridge.sim_time * 1e9))


def test_impulse_changes_velocity_at_once(harness):
    h = harness(mode='lockstep', lockstep_timeout=5.0)
    h.command = list(h.bridge.observation.joints.effort)
    h.run_ticks(10)
    before = _settle(h)
    impulse = TwistStamped()
    impulse.twist.linear.x = 0.2
    impulse.twist.angular.y = 0.5
    h.impulse_pub.publish(impulse)
    assert h.wait_log('impulse: delta x_dot 0.2 m/s')
    after = h.truth_at(h.run_ticks(1)[-1].header.stamp)
    assert ns(after.header.stamp) == ns(before.header.stamp) + MS
    # One 1 ms step of dynamics separates the two states.
    assert after.twist.twist.linear.x - before.twist.twist.linear.x == pytest.approx(
        0.2, abs=0.02)
    assert after.twist.twist.angular.y - before.twist.twist.angular.y == pytest.approx(
        0.5, abs=0.05)

    bad = TwistStamped()
    bad.twist.linear.x = math.nan
    h.impulse_pub.publish(bad)
    assert h.wait_log('rejected impulse: linear.x = nan is not finite')


def test_push_changes_momentum_by_wrench_times_duration(harness):
    duration, force, torque = 0.05, 40.0, 5.0  # [s], [N], [N m]
    h = harness(mode='lockstep', lockstep_timeout=5.0, push_duration=duration,
                diagnostics_period=0.05)
    h.command = list(h.bridge.observation.joints.effort)
    h.run_ticks(5)
    before = _settle(h)
    push = WrenchStamped()
    push.header.frame_id = 'world'
    push.wrench.force.x = force
    push.wrench.torque.y = torque
    h.push_pub.publish(push)
    assert h.wait_log('push: force [40.0, 0.0, 0.0] N, torque [0.0, 5.0, 0.0] N m')
    steps = int(round(duration / 0.001))
    after = h.truth_at(h.run_ticks(steps)[-1].header.stamp)
    assert ns(after.header.stamp) == ns(before.header.stamp) + steps * MS
    config = SimConfig()
    # Linear momentum m dv = F dt (the point foot transmits no horizontal force while
    # the CoM is above it); the trunk's angular momentum J d(theta_dot) = tau dt (the
    # hip torque loops hold zero torque, so the legs barely resist).
    gained = after.twist.twist.linear.x - before.twist.twist.linear.x
    assert gained == pytest.approx(force * duration / config.total_mass, rel=0.05)
    spun = after.twist.twist.angular.y - before.twist.twist.angular.y
    assert spun == pytest.approx(torque * duration / config.trunk_pitch_inertia, rel=0.05)

    wrong = WrenchStamped()
    wrong.header.frame_id = 'trunk'
    h.push_pub.publish(wrong)
    assert h.wait_log("push frame_id 'trunk' is not supported")
    nan = WrenchStamped()
    nan.wrench.torque.z = math.inf
    h.push_pub.publish(nan)  # its log line is throttled: the diagnostics count it

    def simulation_values():
        return [{kv.key: kv.value for kv in st.values} for a in list(h.diagnostics)
                for st in a.status if st.name == 'sim_bridge: simulation']
    assert h.wait_for(lambda: any(
        v['rejected_disturbances'] == '2' and 'torque.z = inf is not finite'
        in v['last_disturbance_rejection'] for v in simulation_values()), 5.0)


def test_bad_commands_are_dropped_and_reported(harness):
    h = harness(mode='lockstep', lockstep_timeout=5.0, diagnostics_period=0.05)
    good = [0.5, 1.0, -0.5, -1.0]
    h.command = good
    h.run_ticks(1)
    waiting_at = ns(_settle(h).header.stamp)
    h.send([1.0, 2.0, 3.0])
    assert h.wait_log('dropped effort command: effort command has 3 values, expected 4')
    h.send([1.0, math.nan, 3.0, 4.0])
    status, values = h.commands_status(lambda s, v: v['rejected_commands'] == '2')
    assert 'data[1] = nan is not finite' in values['last_rejection']
    h.commands_status(lambda s, v: s.level == DiagnosticStatus.ERROR
                      and 'rejected' in s.message)
    assert values['accepted_commands'] == '1'
    assert values['efforts'] == '0.5 1 -0.5 -1'  # the good command is still held
    # Dropped commands do not advance lockstep.
    assert round(h.bridge.sim_time * 1e9) == waiting_at
    assert max(ns(m.header.stamp) for m in list(h.joint_states)) == waiting_at


def test_command_timeout_zeroes_the_efforts(harness):
    timeout_ms = 20
    h = harness(mode='lockstep', lockstep_timeout=0.005, command_timeout=timeout_ms / 1000,
                diagnostics_period=0.05, **{'actuators.mode': 'ideal'})
    command = [0.5, 1.0, -0.5, -1.0]
    h.send(command)
    # Ideal actuators: the measured effort is the one applied over the last step.
    assert h.wait_for(lambda: any(list(m.effort) == command for m in list(h.joint_states)),
                      10.0), 'the command was never applied'
    first = next(ns(m.header.stamp) for m in h.joint_states if list(m.effort) == command)
    assert h.wait_for(lambda: ns(h.joint_states[-1].header.stamp) > first + 60 * MS, 20.0)
    held = zeroed = 0
    for js in h.joint_states:
        age_ms = (ns(js.header.stamp) - first) / MS  # age of the command when applied
        if 0 <= age_ms < timeout_ms:
            assert list(js.effort) == command, age_ms
            held += 1
        elif age_ms > timeout_ms:
            assert list(js.effort) == [0.0] * 4, age_ms
            zeroed += 1
    assert held == timeout_ms and zeroed >= 30
    status, values = h.commands_status(lambda s, v: v['timed_out'] == 'true')
    assert status.level == DiagnosticStatus.WARN and 'timed out' in status.message
    assert values['efforts'] == '0 0 0 0'


def test_reset_service_and_parameters(harness):
    h = harness(mode='lockstep', lockstep_timeout=5.0)
    h.run_ticks(30)   # zero efforts: the robot starts to sag
    last = _settle(h)
    assert h.reset_client.wait_for_service(timeout_sec=5.0)

    def reset():
        future = h.reset_client.call_async(Trigger.Request())
        assert h.wait_for(future.done, 5.0)
        return future.result()
    response = reset()
    assert response.success, response.message
    state = h.truth_at(ns(last.header.stamp) + MS)  # time never goes back
    assert state.twist.twist.linear.x == pytest.approx(0.0, abs=1e-6)
    assert state.pose.pose.position.z == pytest.approx(SimConfig().com_height, abs=1e-3)

    # A perturbed reset through the (run-time changeable) initial-state parameters.
    result = h.bridge.set_parameters([Parameter('initial_x_dot', value=0.1)])[0]
    assert result.successful, result.reason
    assert reset().success
    state = h.truth_at(ns(state.header.stamp) + MS)
    assert state.twist.twist.linear.x == pytest.approx(0.1, abs=1e-3)

    rejected = h.bridge.set_parameters([Parameter('command_timeout', value=-1.0)])[0]
    assert not rejected.successful and 'command_timeout' in rejected.reason
    read_only = h.bridge.set_parameters([Parameter('mode', value='realtime')])[0]
    assert not read_only.successful and 'read-only' in read_only.reason
    ok = h.bridge.set_parameters([Parameter('command_timeout', value=0.25)])[0]
    assert ok.successful and h.bridge._filter.command_timeout == 0.25


@pytest.mark.parametrize('name, value, reason', [
    ('mode', 'fast', "mode must be one of ('realtime', 'lockstep')"),
    ('command_timeout', 0.0, 'command_timeout out of range'),
    ('push_duration', math.inf, 'push_duration'),
    ('joints', ['a', 'b'], 'joints must name the 4 joints'),
    ('robot.trunk_mass', -1.0, 'robot.trunk_mass: trunk_mass must be a finite number > 0'),
    ('actuators.mode', 'magic', 'actuators.mode'),
    ('use_sim_time', True, 'use_sim_time must stay false'),
    ('robot.joint_names', ['a', 'b', 'c', 'd'], 'and robot.joint_names'),
    ('robot.time_step', 0.05, 'robot.time_step: time_step must be <= 0.01 s'),
])
def test_start_up_parameters_are_validated(context, name, value, reason):
    with pytest.raises(InvalidParameterValueException) as info:
        SimBridgeNode(context=context, parameter_overrides=[Parameter(name, value=value)])
    assert reason in str(info.value)


def _node_from_params_file(path):
    """Start a bridge in its own context with ``--params-file path``; return its values."""
    ctx = Context()
    rclpy.init(context=ctx, args=['--ros-args', '--params-file', str(path)])
    try:
        node = SimBridgeNode(context=ctx)
        try:
            return {name: node.get_parameter(name).value
                    for name in ('mode', 'command_timeout', 'robot.trunk_mass',
                                 'actuators.knee.torque_limit')}
        finally:
            node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_config_sim_yaml_is_a_valid_params_file():
    values = _node_from_params_file(REPO / 'config' / 'sim.yaml')
    assert values == {'mode': 'realtime', 'command_timeout': 0.1, 'robot.trunk_mass': 20.0,
                      'actuators.knee.torque_limit': 60.0}


def test_bad_yaml_values_are_rejected_at_start_up(tmp_path):
    text = (REPO / 'config' / 'sim.yaml').read_text()
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace('lockstep_timeout: 0.1 ', 'lockstep_timeout: -0.1 '))
    with pytest.raises(InvalidParameterValueException, match='lockstep_timeout'):
        _node_from_params_file(bad)


def _run_executable(*ros_args, until=None, timeout=30.0):
    """Run ``python -m sim_bridge.node`` (what ``ros2 run hip_reflex sim_bridge`` starts)."""
    import os
    import signal
    import subprocess
    import sys
    import sim_bridge
    env = dict(os.environ)
    # The same sim_bridge this test imported (the colcon install under `make test`).
    root = str(Path(sim_bridge.__file__).resolve().parents[1])
    env['PYTHONPATH'] = os.pathsep.join(
        [root] + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    proc = subprocess.Popen([sys.executable, '-m', 'sim_bridge.node', '--ros-args', *ros_args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    lines = []
    try:
        deadline = time.monotonic() + timeout
        while until is not None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if until in line:
                time.sleep(0.5)  # let it run a little
                proc.send_signal(signal.SIGINT)
                break
        out, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, ''.join(lines) + out


def test_executable_starts_and_stops_cleanly_on_sigint():
    code, output = _run_executable('-p', 'mode:=lockstep', until='sim_bridge up')
    assert 'sim_bridge up: mode=lockstep' in output
    assert code == 0, output
    assert 'Traceback' not in output


def test_executable_exits_with_a_reason_on_a_bad_parameter():
    code, output = _run_executable('-p', 'mode:=fast')
    assert code == 1
    assert "mode must be one of ('realtime', 'lockstep')" in output
    assert 'Traceback' not in output


def test_a_runaway_state_is_never_published_reported_as_error_and_reset(harness):
    from sim_bridge.plant import GroundTruth, Observation
    h = harness(mode='lockstep', lockstep_timeout=5.0)
    h.command = list(h.bridge.observation.joints.effort)
    h.run_ticks(5)
    plant = h.bridge._plant
    real_step = plant.step
    blown = []

    def exploding_step(efforts):
        obs = real_step(efforts)
        if not blown:  # one step of a blown-up simulation: CoM flung at 80 m/s, 40 m up
            blown.append(obs.time)
            t = obs.truth
            obs = Observation(obs.time, obs.joints, obs.imu, GroundTruth(
                np.array([t.com_position_world[0], 0.0, 40.0]), np.array([80.0, 0.0, 9.0]),
                t.foot_position_world, t.trunk_pitch, t.trunk_pitch_rate,
                t.foot_contact_force_world, True))
        return obs
    plant.step = exploding_step
    states = h.run_ticks(5)
    assert blown
    assert h.wait_log('simulation runaway (CoM speed 80.5 m/s > 10 m/s')
    # No published ground truth shows the blow-up; the robot is back at standing.
    assert all(abs(m.twist.twist.linear.x) < 10.0 and m.pose.pose.position.z < 2.0
               for m in list(h.truths))
    last = h.truth_at(states[-1].header.stamp)
    assert last.pose.pose.position.z == pytest.approx(0.4, abs=0.02)

    def runaway_error():
        for array in list(h.diagnostics):
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if (status.name == 'sim_bridge: simulation'
                        and status.level == DiagnosticStatus.ERROR
                        and values.get('runaways') == '1'):
                    return True
        return False
    assert h.wait_for(runaway_error, 5.0)


def test_robot_description_is_the_simulated_urdf_and_latched(harness):
    """A late subscriber (RViz, Foxglove, a tool) gets the URDF the simulator loaded."""
    from sim_bridge.qos import DESCRIPTION_QOS
    from sim_bridge.urdf_model import build_urdf
    from std_msgs.msg import String
    h = harness(mode='lockstep')
    received = []
    h.probe.create_subscription(String, '/robot_description', received.append, DESCRIPTION_QOS)
    assert h.wait_for(lambda: received, 5.0)
    urdf = received[0].data
    assert urdf == build_urdf(h.bridge._plant.config)
    assert '<robot' in urdf and all(f'name="{j}"' in urdf for j in h.bridge.config.joints)
