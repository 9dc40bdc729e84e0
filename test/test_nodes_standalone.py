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
import signal
import subprocess
import sys
import time

from hip_reflex.eval.processes import stop_process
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
    for name in ('disturbance_classifier', 'primitive_generator', 'lqr_fallback'):
        assert state_of(h, name) == 'active'  # each a lifecycle node, active by itself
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


#: [s] A query not answered in this long is sent again (:func:`lifecycle_call`).
RESEND = 2.0


def lifecycle_call(h, node_name, service, request, timeout=10.0):
    """
    Call ``/<node>/<service>`` as ``ros2 lifecycle get|set`` does; return the response.

    ``get_state`` is sent again every :data:`RESEND` seconds until it is
    answered or ``timeout`` passes: a new client's first response can be lost
    when the service answers before its response writer has matched the
    client's reader (the rmw service discovery race, ros2/ros2#1253). Here
    the first ``get_state`` after the node started went unanswered for 10 s
    in 2 of 7 fresh-clone CI runs, with the service ready. A transition is
    sent once: it is not idempotent.
    """
    from lifecycle_msgs.srv import ChangeState, GetState
    kind = {'get_state': GetState, 'change_state': ChangeState}[service]
    client = h.node.create_client(kind, f'/{node_name}/{service}')
    try:
        assert h.spin_until(client.service_is_ready, timeout), f'no /{node_name}/{service}'
        deadline = time.monotonic() + timeout
        wait = RESEND if service == 'get_state' else timeout
        while True:
            future = client.call_async(request)
            left = deadline - time.monotonic()
            if h.spin_until(future.done, min(wait, max(left, 0.0))):
                return future.result()
            assert wait < timeout and left > wait, f'/{node_name}/{service} did not answer'
    finally:
        h.node.destroy_client(client)


def state_of(h, node_name):
    """Return the lifecycle state label of a node over DDS."""
    from lifecycle_msgs.srv import GetState
    return lifecycle_call(h, node_name, 'get_state', GetState.Request()).current_state.label


def change(h, node_name, transition_id):
    """Request a lifecycle transition over DDS; return whether it succeeded."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    request = ChangeState.Request(transition=Transition(id=transition_id))
    return lifecycle_call(h, node_name, 'change_state', request).success


@pytest.fixture
def one_lqr(ros, request):
    """Start a standalone ``lqr_fallback`` subprocess (extra ``-p`` arguments from the test)."""
    extra = getattr(request, 'param', ())
    proc = subprocess.Popen(command_line('lqr_fallback', '-p', f'control_rate:={RATE}',
                                         '-p', 'sensor_timeout:=5.0', *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    from hip_reflex.model.robot_model import RobotModel
    harness = Harness(RobotModel(), [])
    yield harness, proc
    harness.close()
    stop_process(proc)


def test_standalone_stage_lifecycle_over_dds(one_lqr):
    from lifecycle_msgs.msg import Transition
    h, proc = one_lqr
    assert state_of(h, 'lqr_fallback') == 'active', proc.poll()  # autostart
    for k in range(5):
        assert feed(h, k * DT, x=0.002), f'no command at tick {k}'
    before = len(h.commands)
    assert change(h, 'lqr_fallback', Transition.TRANSITION_DEACTIVATE)
    assert state_of(h, 'lqr_fallback') == 'inactive'
    assert h.spin_until(lambda: len(h.commands) > before, 3.0)
    for k in range(5, 10):
        feed(h, k * DT, x=0.002)
    h.spin_for(0.2)
    assert len(h.commands) == before + 1  # one final safe command, then none
    safe = h.commands[-1]
    assert safe[0] == 0.0 and safe[2] == 0.0 and safe[1] != 0.0  # hips 0, knees held
    assert change(h, 'lqr_fallback', Transition.TRANSITION_ACTIVATE)
    out = feed(h, 10 * DT, x=0.002)
    assert len(out) == 1 and out[0][0] != 0.0  # the LQR holds balance again


@pytest.mark.parametrize('one_lqr', [('-p', 'autostart:=false')], indirect=True)
def test_standalone_stage_without_autostart_waits_for_configure_and_activate(one_lqr):
    from lifecycle_msgs.msg import Transition
    h, proc = one_lqr
    assert state_of(h, 'lqr_fallback') == 'unconfigured', proc.poll()
    for k in range(3):
        feed(h, k * DT)
    assert h.commands == []
    assert change(h, 'lqr_fallback', Transition.TRANSITION_CONFIGURE)
    assert change(h, 'lqr_fallback', Transition.TRANSITION_ACTIVATE)
    assert state_of(h, 'lqr_fallback') == 'active'
    assert len(feed(h, 3 * DT, x=0.002)) == 1


#: What only the simulator, the demo and the tests need.
SIM_DEMO_TEST_ONLY = ('pybullet', 'pybullet_data', 'matplotlib', 'mcap', 'mcap_ros2', 'rosbags')


def test_the_reflex_runs_where_pybullet_matplotlib_and_bag_libraries_are_missing(ros, tmp_path):
    # Shadow each library with a module that fails to import, first on the path.
    for name in SIM_DEMO_TEST_ONLY:
        (tmp_path / f'{name}.py').write_text(f"raise ImportError('{name} is not installed')\n")
    env = dict(os.environ, PYTHONPATH=f'{tmp_path}{os.pathsep}{os.environ.get("PYTHONPATH", "")}')
    for name in SIM_DEMO_TEST_ONLY:  # the shadowing works
        probe = subprocess.run([sys.executable, '-c', f'import {name}'], env=env,
                               capture_output=True, text=True, timeout=60)
        assert probe.returncode != 0 and 'is not installed' in probe.stderr, name
    proc = subprocess.Popen(command_line('reflex_node', '-p', f'control_rate:={RATE}',
                                         '-p', 'sensor_timeout:=5.0'), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    from hip_reflex.model.robot_model import RobotModel
    h = Harness(RobotModel(), [])
    try:
        assert h.spin_until(lambda: h.joint_pub.get_subscription_count() >= 1
                            and h.imu_pub.get_subscription_count() >= 1
                            and h.node.count_publishers('/effort_controller/commands') >= 1,
                            30.0), proc.poll()
        commanded = [feed(h, k * DT, x=0.002) for k in range(8)]
        assert all(len(out) == 1 for out in commanded[3:]), commanded  # after discovery
    finally:
        h.close()
        proc.send_signal(signal.SIGINT)
        try:
            output, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            output, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, output
    assert 'Traceback' not in output and 'is not installed' not in output, output
