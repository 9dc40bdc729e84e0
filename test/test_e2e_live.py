"""
End to end, the way a user runs it: installed executables, standing, then pushed.

Each test launches ``sim_bridge`` and ``reflex_node`` from the colcon install
with the launch file's YAML (:mod:`hip_reflex.eval.live_trial`), lets the robot
stand for 3 s, pushes it while it runs (an impulse on ``/sim_bridge/impulse``
and a wrench on ``/push``), judges the recovery on the simulator's ground
truth, and ends both processes with SIGINT: they must exit cleanly, and the
reflex's last command must be the safe one (hips 0 N m).  Real time is the
acceptance mode; lockstep is the same protocol, deterministic.
"""

import math
import os
import signal
import subprocess
import time

from hip_reflex.eval.live_trial import executable, PAPER_PUSHES, Push, run_session
import pytest

pytestmark = pytest.mark.ros

#: The paper's UTB push as an impulse and its STB push as a 0.1 s wrench.
PUSHES = [PAPER_PUSHES['UTB'], PAPER_PUSHES['STB wrench']]


def check_session(results):
    for result in results:
        assert result.recovered, (result.push.label(), result.mode, result.fell,
                                  result.peak_pitch)
        assert result.recovery_time < 3.0, result.recovery_time
    shared = results[0]
    assert shared.clean_exit, (shared.exit_codes, shared.logs['reflex_node'][-2000:])
    assert shared.final_command is not None and shared.final_command[0] == 0.0 \
        and shared.final_command[2] == 0.0, shared.final_command
    # The timing is measured and reported; the gate never closed on the nominal robot.
    assert math.isfinite(shared.count('reflex_node', 'tick_period_s'))
    assert math.isnan(shared.count('primitive_generator', 'model_gate_closed'))
    assert shared.max_speed < 10.0


@pytest.mark.parametrize('mode', ['realtime', 'lockstep'])
def test_standing_robot_pushed_while_running_recovers(mode):
    check_session(run_session(PUSHES, mode=mode, stand=3.0, after=3.5))


def test_a_fall_ends_on_the_ground_and_the_next_push_is_served_again():
    # Far beyond the capture limit: the robot falls, the user resets it, it stands.
    results = run_session([Push('impulse', 0.6, 0.0), Push('impulse', 0.6, 0.0),
                           Push('impulse', 0.1, 0.0)], mode='realtime', stand=3.0,
                          after=3.0)
    assert results[0].fell and results[1].fell
    last = results[2]
    assert last.recovered, (last.fell, last.peak_pitch, last.push_stamp, len(last.truth),
                            last.messages('primitive_generator'),
                            last.count('primitive_generator', 'model_gate_closed'))
    shared = results[0]
    assert shared.max_speed < 10.0  # no blow-up reached the ground truth
    assert shared.clean_exit


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_reflex_node_sends_a_final_safe_command_and_exits_cleanly(sig):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('final_command_probe', context=context)
    got = []
    node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                             lambda m: got.append(list(m.data)),
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    proc = subprocess.Popen([executable('reflex_node')], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
    try:
        deadline = time.monotonic() + 20.0
        while node.count_publishers('/effort_controller/commands') < 1 \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)  # up and spinning (no sensors: it only watches)
        proc.send_signal(sig)
        deadline = time.monotonic() + 10.0
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.02)
        output = proc.communicate(timeout=10.0)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, output
    assert 'Traceback' not in output and 'RCLError' not in output, output
    assert got, 'no final command'
    hips = got[-1][0], got[-1][2]
    assert hips == (0.0, 0.0), got[-1]
    # Knees: the gravity feed-forward of the standing pose (docs/nodes.md).
    assert got[-1][1] == got[-1][3] and got[-1][1] != 0.0


def test_two_simulated_robots_in_one_graph_each_recover_their_own_push():
    """/robot1 and /robot2, each a simulator and a reflex (the launch file's namespace:=)."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from hip_reflex.eval.installed import config_file
    from hip_reflex.eval.processes import stop_process
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    robots = ('robot1', 'robot2')
    procs = []
    for ns in robots:  # what sim_push_recovery.launch.py namespace:=<ns> starts
        procs.append(subprocess.Popen(
            [executable('sim_bridge'), '--ros-args', '-r', f'__ns:=/{ns}', '--params-file',
             config_file('sim.yaml'), '-p', 'mode:=lockstep'],
            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT))
        procs.append(subprocess.Popen(
            [executable('reflex_node'), '--ros-args', '-r', f'__ns:=/{ns}', '-r',
             '/clock:=clock', '--params-file', config_file('reflex.yaml'), '-p',
             'use_sim_time:=true'], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT))
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('two_robots_observer', context=context)
    truth = {ns: [] for ns in robots}  # (t, x_dot, pitch, pitch rate, z)
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for ns in robots:
        node.create_subscription(
            Odometry, f'/{ns}/sim_bridge/ground_truth',
            lambda m, ns=ns: truth[ns].append((
                m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.twist.twist.linear.x,
                2.0 * math.atan2(m.pose.pose.orientation.y, m.pose.pose.orientation.w),
                m.twist.twist.angular.y, m.pose.pose.position.z)), reliable)
    impulse = {ns: node.create_publisher(TwistStamped, f'/{ns}/sim_bridge/impulse', 10)
               for ns in robots}
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + 240.0

    def sim_time(ns):
        return truth[ns][-1][0] if truth[ns] else -1.0

    def spin_until(predicate):
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return predicate()

    def push(ns, x_dot, theta_dot):
        msg = TwistStamped()
        msg.twist.linear.x, msg.twist.angular.y = x_dot, theta_dot
        impulse[ns].publish(msg)
        return sim_time(ns)

    def after(ns, start):
        return [row for row in truth[ns] if row[0] >= start]

    try:
        assert spin_until(lambda: all(sim_time(ns) > 3.0 for ns in robots))  # stood 3 s
        pushed1 = push('robot1', 0.2, 0.5)  # the paper's UTB push, robot1 only
        quiet2 = sim_time('robot2')
        assert spin_until(lambda: sim_time('robot1') > pushed1 + 3.0)
        pushed2 = push('robot2', 0.0, 1.0)  # a trunk push, robot2 only
        assert spin_until(lambda: sim_time('robot2') > pushed2 + 3.0)
        end1, end2 = truth['robot1'][-1], truth['robot2'][-1]
        for end in (end1, end2):  # both upright and at rest again
            assert abs(end[1]) < 0.02 and abs(end[2]) < 0.01 and abs(end[3]) < 0.05, end
            assert end[4] > 0.35, end
        # robot1 was pushed (its velocity jumped), robot2 not, until its own push
        assert max(abs(r[1]) for r in after('robot1', pushed1)) > 0.15
        before2 = [r for r in after('robot2', quiet2) if r[0] < pushed2]
        assert before2 and max(abs(r[1]) for r in before2) < 0.01
        assert max(abs(r[3]) for r in after('robot2', pushed2)) > 0.5
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        for proc in procs:
            stop_process(proc)


def test_in_the_users_protocol_the_reflex_is_no_slower_than_the_lqr():
    """Standing, then pushed (lockstep): the paper's pushes, reflex vs the tuned LQR."""
    pushes = [PAPER_PUSHES[name] for name in ('STB', 'UTB', 'trunk')]
    reflex = run_session(pushes, mode='lockstep', stand=3.0, after=3.5)
    lqr = run_session(pushes, mode='lockstep', controller='lqr', stand=3.0, after=3.5)
    for r, base in zip(reflex, lqr):
        print(f'{r.push.label()}: reflex {r.recovery_time:.3f} s, LQR '
              f'{base.recovery_time:.3f} s ({r.recovery_time / base.recovery_time:.2f})')
    for r, base in zip(reflex, lqr):
        assert r.recovered and base.recovered, (r.push.label(), r.fell, base.fell)
        assert r.recovery_time <= base.recovery_time, r.push.label()


@pytest.mark.parametrize('enabled', [True, False])
def test_an_unmodelled_payload_stands_upright_before_and_after_a_push_in_real_time(enabled):
    """
    The trunk's CoM 3 cm fore of the hip, the reflex not told: ``payload.enabled``.

    With the estimate the robot stands upright before the push and 3 s after
    it (|theta| <= 0.01 rad, the CoM over the feet); without it, it leans
    (the simulator holds the robot at its start until the first command, so
    the reflex's first sample is of a robot at rest).
    """
    results = run_session([Push('impulse', 0.0, 1.0)], mode='realtime', stand=3.0, after=3.5,
                          reflex_params={'payload.enabled': enabled},
                          sim_params={'robot.trunk_com_offset_x': 0.03})
    result = results[0]
    rows = result.truth  # (t, x, x_dot, theta, theta_dot, z) from 0.5 s before the push
    before = [abs(r[3]) for r in rows if r[0] < result.push_stamp]
    assert before
    if enabled:
        assert not result.fell, (result.peak_pitch, result.messages('primitive_generator'))
        settled = [(abs(r[3]), abs(r[1])) for r in rows if r[0] >= result.push_stamp + 3.0]
        assert settled
        assert max(before) <= 0.01, max(before)
        assert max(p for p, _ in settled) <= 0.01, settled[-1]
        assert max(x for _, x in settled) <= 0.005
        assert results[0].clean_exit
    else:
        assert min(before) > 0.3  # the plain LQR rests leaning (and the push may fell it)
