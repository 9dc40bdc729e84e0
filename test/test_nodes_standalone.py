"""
The three nodes as separate executables (subprocesses) over DDS.

Standalone, each node subscribes the sensors itself; the generator plans on
the classifier's ``~/disturbance`` and the LQR yields while the generator's
``~/active`` is true or a tick lies in the last ``~/plan`` window.  These
arrive over DDS, so at the push and at the hand-over a tick can be commanded
by both or by neither (docs/nodes.md): the test asserts one commander inside
the primitive window and the LQR outside it, and reports the boundary ticks.
Also: a refused start-up parameter ends the executable with the reason.
"""

import math
import os
from pathlib import Path
import subprocess
import sys

import pytest
import rclpy
from test_nodes_harness import Harness

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
PREFIX = REPO / 'install' / 'hip_reflex'
MODULES = {'disturbance_classifier': 'classifier_node', 'primitive_generator': 'generator_node',
           'lqr_fallback': 'lqr_node', 'reflex_node': 'reflex_node'}
RATE = 200.0
DT = 1.0 / RATE


def command_line(executable, *ros_args):
    """Return the installed executable if there is an install, else the module's main."""
    installed = PREFIX / 'lib' / 'hip_reflex' / executable
    if installed.is_file() and os.access(installed, os.X_OK):
        head = [str(installed)]
    else:
        module = f'hip_reflex.nodes.{MODULES[executable]}'
        head = [sys.executable, '-c', f'import sys; from {module} import main; sys.exit(main())']
    return head + ['--ros-args', *ros_args]


@pytest.fixture(scope='module')
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def standalone(ros):
    # The plan is checked against the open-loop primitive at full torque (the
    # default controller is the closed-loop reflex, covered by test_e2e_paper).
    extra = {'primitive_generator': ('-p', 'controller:=open_loop',
                                     '-p', 'torque_headroom:=1.0')}
    procs = [subprocess.Popen(command_line(name, '-p', f'control_rate:={RATE}', '-p',
                                           'sensor_timeout:=5.0', *extra.get(name, ())),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for name in ('disturbance_classifier', 'primitive_generator', 'lqr_fallback')]
    from hip_reflex.model.robot_model import RobotModel
    harness = Harness(RobotModel(), [])
    yield harness, procs
    harness.close()
    for proc in procs:
        proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def feed(h, stamp, **state):
    """Feed one tick; return all commands it produced (bounded extra wait for a second)."""
    before = len(h.commands)
    h.publish(stamp, **state)
    h.spin_until(lambda: len(h.commands) > before, 3.0)
    h.spin_for(0.01)
    return h.commands[before:]


def test_standalone_nodes_detect_plan_command_and_yield(standalone):
    h, procs = standalone
    ok = h.spin_until(lambda: h.joint_pub.get_subscription_count() >= 3
                      and h.node.count_publishers('/effort_controller/commands') >= 2, 20.0)
    assert ok, [p.poll() for p in procs]
    for k in range(20):
        feed(h, k * DT)
    assert h.commands, 'no command from the standalone LQR'
    assert h.commands[-1][0] == pytest.approx(0.0, abs=1e-9)  # standing: LQR torque 0
    push = {'x': 0.005, 'x_dot': 0.2}
    t0 = 20 * DT
    per_tick = [feed(h, t0, **push)]
    assert h.spin_until(lambda: h.disturbances and h.plans, 5.0), (
        len(h.disturbances), len(h.plans), len(h.states), [p.poll() for p in procs])
    plan = h.plans[-1]
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in plan.points]
    t_a, t_b, t_end = times[1:]
    k = 1
    while k * DT < t_end + 0.05:
        per_tick.append(feed(h, t0 + k * DT, **push))
        k += 1
    inside = [(i * DT, out) for i, out in enumerate(per_tick) if 0.05 < i * DT < t_end - 0.02]
    for t, out in inside:
        assert len(out) == 1, f'{len(out)} commands at t = {t}'
        tau = 20.0 if (t < t_a - DT or t_b < t < t_end - DT) else None
        if tau is not None and not (t_a - DT <= t <= t_a + DT):
            assert -2.0 * out[0][0] == pytest.approx(tau, abs=1e-6), f't = {t}'
    after = [out for i, out in enumerate(per_tick) if i * DT > t_end + 0.02]
    assert after and all(len(out) == 1 for out in after)
    assert h.active and h.active[-1] is False
    boundary = sum(1 for out in per_tick if len(out) != 1)
    print(f'\nstandalone: {boundary} of {len(per_tick)} ticks had 0 or 2 commands '
          '(the push and hand-over races; reflex_node has none)')
    assert all(math.isfinite(e) for out in per_tick for c in out for e in c)


def test_refused_start_up_parameter_exits_with_the_reason(ros):
    out = subprocess.run(command_line('reflex_node', '-p', 'tau_max:=-1.0'),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    assert 'tau_max' in out.stderr
