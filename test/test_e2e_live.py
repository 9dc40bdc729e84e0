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
