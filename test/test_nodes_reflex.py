"""
The composed ``reflex_node`` over real rclpy and DDS, fed tick by tick.

A feeder node publishes ``/joint_states`` and ``/imu/data`` of a standing
robot (joint angles from the leg kinematics, conventions.md) and records the
effort commands, the disturbance, the plan and the diagnostics.  Expected
values are computed independently here: the static knee torque from the
shank's moment balance, the LQR gain from scipy's Riccati solver, the STB
duration from the closed form (Eq. 17 corrected) with a root finder, the
per-tick mean torque from the plan's switching times.
"""

import math

from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.nodes.layouts import DISTURBANCE_LABELS
from hip_reflex.nodes.reflex_node import ReflexNode
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from scipy.linalg import solve_continuous_are
from scipy.optimize import brentq
from test_nodes_harness import Harness, static_knee_effort, status_values

pytestmark = pytest.mark.ros

RATE = 200.0  # [Hz] control rate of these tests
DT = 1.0 / RATE  # [s] stamp spacing of the fed ticks


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


#: These tests check the open-loop primitive and the LQR against closed forms of the
#: nominal robot: pin the paper's open-loop controller (full torque, no planner
#: limits), the nominal LIPFM and the LQR weights they were written for (the defaults
#: are the closed-loop reflex on the identified model with the tuned weights,
#: covered by test_e2e_paper).
NOMINAL_OPEN_LOOP = {'controller': 'open_loop', 'torque_headroom': 1.0, 'theta_max': 0.0,
                     'mu': 0.0, 'lipfm.mass_scale': 1.0, 'lipfm.com_height_scale': 1.0,
                     'lipfm.inertia_scale': 1.0, 'q': [400.0, 10.0, 20.0, 2.0], 'r': 0.05,
                     # the harness's states are set, not the response to the torque:
                     # nothing to identify (test_nodes_params covers the setting)
                     'adaptation.enabled': False}


def make(**overrides):
    """Return (reflex, harness) with test overrides (long sensor timeout by default)."""
    values = {'control_rate': RATE, 'sensor_timeout': 5.0, **NOMINAL_OPEN_LOOP}
    values.update(overrides)
    reflex = ReflexNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    harness = Harness(reflex.parameters.config.model, reflex.nodes(),
                      lambda: reflex.sensor_input.estimator)
    return reflex, harness


@pytest.fixture
def rig():
    reflex, harness = make()
    yield reflex, harness
    harness.close()
    for node in reflex.nodes():
        node.destroy_node()


def lipfm_numbers(model):
    """Return (m, z0, omega, Phi, J) computed from the model's masses."""
    mass = model.trunk_mass + 2 * (model.thigh_mass + model.shank_mass)
    omega = math.sqrt(model.gravity / model.com_height)
    phi = model.hip_torque_limit / (mass * model.com_height * omega)
    return mass, model.com_height, omega, phi, model.trunk_inertia


def lqr_gain(model, q, r):
    """Continuous LQR gain of the LIPFM (paper Eqs. 3-4), independently of the package."""
    mass, z0, omega, _, inertia = lipfm_numbers(model)
    a = np.array([[0, 1, 0, 0], [omega ** 2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], float)
    b = np.array([[0.0], [-1.0 / (mass * z0)], [0.0], [1.0 / inertia]])
    p = solve_continuous_are(a, b, np.diag(q), np.array([[r]]))
    return (b.T @ p / r)[0]


def mean_torque(times, sign, tau_max, t0, t1):
    """Mean of the bang-bang-bang torque over [t0, t1) from its switching times."""
    t_a, t_b, t_end = times
    total = 0.0
    for start, end, value in ((0.0, t_a, sign), (t_a, t_b, -sign), (t_b, t_end, sign)):
        total += value * tau_max * max(0.0, min(end, t1) - max(start, t0))
    return total / (t1 - t0)


def seconds(duration):
    return duration.sec + duration.nanosec * 1e-9


def test_standing_commands_values_order_and_names(rig):
    reflex, h = rig
    model = h.model
    q_hip, q_knee = standing_pose(model)
    knee = static_knee_effort(model, q_hip, q_knee)
    for k in range(10):
        out = h.tick(k * DT)
        assert len(out) == 1, f'tick {k}: {len(out)} commands'
        hip_l, knee_l, hip_r, knee_r = out[0]
        assert hip_l == pytest.approx(0.0, abs=1e-9) and hip_r == pytest.approx(0.0, abs=1e-9)
        assert knee_l == pytest.approx(knee, rel=1e-9) and knee_r == pytest.approx(knee, rel=1e-9)
    # Joints are matched by name: a shuffled message gives the same command, in joints order.
    shuffled = ('right_knee', 'left_hip', 'right_hip', 'left_knee')
    from hip_reflex.nodes.synthetic import sensor_messages
    joints, imu = sensor_messages(model, 10 * DT, names=shuffled)
    out = h.tick(10 * DT, joints=joints, imu=imu)
    assert len(out) == 1
    assert out[0] == pytest.approx([0.0, knee, 0.0, knee], abs=1e-9)
    # A small offset (below the detection thresholds): the saturated LQR of Eq. 39.
    s = {'x': 0.002, 'x_dot': 0.01, 'theta': 0.01, 'theta_dot': 0.02}
    out = h.tick(11 * DT, **s)
    gain = lqr_gain(model, [400.0, 10.0, 20.0, 2.0], 0.05)
    tau = float(np.clip(-gain @ [s['x'], s['x_dot'], s['theta'], s['theta_dot']], -20, 20))
    assert abs(tau) > 0.5  # the check below is not trivially 0 == 0
    assert out[0][0] == pytest.approx(-tau / 2, rel=1e-6)
    assert out[0][2] == pytest.approx(-tau / 2, rel=1e-6)
    assert not h.disturbances
    for name in ('reflex_node', 'disturbance_classifier', 'primitive_generator',
                 'lqr_fallback'):
        assert h.spin_until(lambda: h.last_status(name) is not None, 3.0), name
        assert h.last_status(name).level == b'\x00', (name, h.last_status(name).message)


def test_ignored_ticks_send_no_command(rig):
    reflex, h = rig
    h.tick(0.0)
    reflex.ignore_ticks_until(2 * DT)
    assert h.tick(DT, expect_command=False) == []
    assert h.tick(2 * DT, expect_command=False) == []
    assert len(h.tick(3 * DT)) == 1
    reflex.ignore_ticks_until(None)
    assert len(h.tick(4 * DT)) == 1
    assert h.spin_until(lambda: h.last_status('reflex_node') is not None and status_values(
        h.last_status('reflex_node')).get('ticks_ignored') == '2', 3.0)


def test_command_rate_is_bounded_by_control_rate(rig):
    reflex, h = rig
    result = reflex.set_parameters([Parameter('control_rate', value=RATE / 2)])
    assert result[0].successful
    for k in range(20):  # messages at twice the control rate
        h.tick(k * DT, expect_command=(k % 2 == 0))
    h.spin_for(0.05)
    assert len(h.commands) == 10


def test_stb_push_planned_and_commanded_in_the_same_tick_then_lqr(rig):
    reflex, h = rig
    model = h.model
    mass, z0, omega, phi, _ = lipfm_numbers(model)
    for k in range(5):
        h.tick(k * DT)
    push = {'x': 0.005, 'x_dot': 0.2}  # the paper's STB push
    t0 = 5 * DT
    out = h.tick(t0, **push)
    assert len(out) == 1
    assert out[0][0] == pytest.approx(-10.0) and out[0][2] == pytest.approx(-10.0)
    assert h.spin_until(lambda: h.disturbances and h.plans, 3.0)
    assert len(h.disturbances) == 1
    msg = h.disturbances[0]
    assert tuple(d.label for d in msg.layout.dim) == DISTURBANCE_LABELS
    v = dict(zip(DISTURBANCE_LABELS, msg.data))
    s0 = omega * push['x'] + push['x_dot']
    assert v['stamp [s]'] == pytest.approx(t0)
    assert v['x0 [m]'] == pytest.approx(push['x'], abs=1e-12)
    assert v['x_dot0 [m/s]'] == pytest.approx(push['x_dot'], abs=1e-12)
    assert v['S0 [m/s]'] == pytest.approx(s0, rel=1e-9)
    assert v['case [1-8]'] == 2  # x0, x_dot0 > 0, trunk upright: Table 1 case 2 (STB, +)
    assert v['kind [1=STB 2=ATB 3=UTB 4=PRATT]'] == 1
    assert v['sign [+1/-1]'] == 1
    assert v['recoverable [1/0]'] == 1
    assert v['margin [1-|S0|/Phi]'] == pytest.approx(1 - s0 / phi, rel=1e-9)
    # The plan: STB a = 1/4, b = 3/4, T from S(T) = 0 (Eq. 17 corrected, docs/paper_notes.md).
    e = math.exp
    t_stb = brentq(lambda t: s0 * e(omega * t) - phi * (
        e(omega * t) - 2 * e(0.75 * omega * t) + 2 * e(0.25 * omega * t) - 1), 1e-3, 5.0,
        xtol=1e-12)
    plan = h.plans[-1]
    assert plan.joint_names == list(model.joint_names)
    times = [seconds(p.time_from_start) for p in plan.points]
    assert times == pytest.approx([0.0, t_stb / 4, 3 * t_stb / 4, t_stb], abs=2e-9)
    assert [p.effort[0] for p in plan.points] == pytest.approx([-10.0, 10.0, -10.0, 0.0])
    assert seconds(plan.header.stamp) == pytest.approx(t0)
    # The episode: the robot is held in the pushed state; one command per tick, the
    # primitive's mean torque inside [t0, t0 + T), the LQR after.
    gain = lqr_gain(model, [400.0, 10.0, 20.0, 2.0], 0.05)
    tau_lqr = float(np.clip(-gain @ [push['x'], push['x_dot'], 0.0, 0.0], -20.0, 20.0))
    n_ticks = int((t_stb + 0.05) / DT)
    handover = None
    for k in range(1, n_ticks):
        stamp = t0 + k * DT
        out = h.tick(stamp, **push)
        assert len(out) == 1, f'tick at {stamp}: {len(out)} commands'
        t = stamp - t0
        if t < t_stb:
            expected = mean_torque((t_stb / 4, 3 * t_stb / 4, t_stb), 1, 20.0, t, t + DT)
            if t + DT > t_stb:  # the primitive ends in this tick: the rest is the LQR's
                expected += (t + DT - t_stb) / DT * tau_lqr
        else:
            handover = handover or k
            expected = tau_lqr
        # A switching-time error dT moves a tick's mean by 2 tau_max dT / DT: 1e-6 N m
        # allows dT = 1.25e-10 s (the root finder and the solver agree far better).
        assert -2 * out[0][0] == pytest.approx(expected, abs=1e-6), f't = {t}'
    assert handover is not None
    h.spin_for(0.05)
    assert len(h.commands) == 5 + n_ticks  # exactly one command per tick, whole episode
    assert h.active[-1] is False and True in h.active
    assert len(h.disturbances) == 1
    assert reflex.commands_per_tick_violations == 0


def test_unrecoverable_push_best_effort_and_error(rig):
    reflex, h = rig
    _, _, _, phi, _ = lipfm_numbers(h.model)
    for k in range(3):
        h.tick(k * DT)
    for k in range(3, 8):
        out = h.tick(k * DT, x_dot=1.3 * phi)
        assert len(out) == 1
        assert out[0][0] == pytest.approx(-10.0) and out[0][2] == pytest.approx(-10.0)
        assert all(math.isfinite(e) for e in out[0])
        assert abs(out[0][1]) <= h.model.knee_torque_limit
    assert h.spin_until(lambda: h.last_status('primitive_generator') is not None
                        and h.last_status('primitive_generator').level == b'\x02', 3.0)
    status = h.last_status('primitive_generator')
    assert 'step required' in status.message
    values = status_values(status)
    assert float(values['last_s0']) == pytest.approx(1.3 * phi, rel=1e-6)
    assert int(values['unrecoverable_pushes']) == 1
    assert dict(zip(DISTURBANCE_LABELS, h.disturbances[0].data))['recoverable [1/0]'] == 0
    out = h.tick(8 * DT)  # it keeps running; S = 0: captured, the best effort ends
    assert len(out) == 1
    assert h.spin_until(lambda: h.last_status('primitive_generator').level == b'\x01', 3.0)
    assert 'required a step' in h.last_status('primitive_generator').message
    assert h.last_status('disturbance_classifier').level == b'\x02'
    for k in range(9, 60):  # standing again for longer than detection.clear_hold
        h.tick(k * DT)
    assert h.spin_until(lambda: h.last_status('disturbance_classifier').level == b'\x00', 3.0)
    assert 'armed' in h.last_status('disturbance_classifier').message


def test_small_margin_warns_with_key_values(rig):
    reflex, h = rig
    _, _, _, phi, _ = lipfm_numbers(h.model)
    h.tick(0.0)
    h.tick(DT, x_dot=0.9 * phi)
    assert h.spin_until(lambda: h.last_status('disturbance_classifier') is not None
                        and h.last_status('disturbance_classifier').level == b'\x01', 3.0)
    values = status_values(h.last_status('disturbance_classifier'))
    assert float(values['margin']) == pytest.approx(0.1, rel=1e-6)
    assert values['case'] == '2'
    assert h.spin_until(lambda: 'solve_time_us' in status_values(
        h.last_status('primitive_generator') or h.last_status('disturbance_classifier')), 3.0)


def test_malformed_and_rejected_samples_are_counted_and_never_used(rig):
    reflex, h = rig
    from hip_reflex.nodes.synthetic import sensor_messages
    model = h.model
    h.tick(0.0)
    joints, imu = sensor_messages(model, DT)
    joints.position[0] = float('nan')
    assert h.tick(DT, joints=joints, imu=imu, expect_command=False) == []
    joints, imu = sensor_messages(model, 2 * DT)
    joints.name = joints.name[1:]
    joints.position, joints.velocity, joints.effort = (joints.position[1:],
                                                       joints.velocity[1:], joints.effort[1:])
    assert h.tick(2 * DT, joints=joints, imu=imu, expect_command=False) == []
    joints, imu = sensor_messages(model, 3 * DT)
    joints.velocity = joints.velocity[:2]
    assert h.tick(3 * DT, joints=joints, imu=imu, expect_command=False) == []
    # A bad quaternion is rejected, and the tick that waited for it is dropped.
    joints, imu = sensor_messages(model, 4 * DT)
    imu.orientation.w = 0.0
    assert h.tick(4 * DT, joints=joints, imu=imu, expect_command=False) == []
    joints, imu = sensor_messages(model, 0.5 * DT)  # older than the last accepted
    assert h.tick(0.5 * DT, joints=joints, imu=imu, expect_command=False) == []
    assert len(h.tick(5 * DT)) == 1
    expected = {'rejected_non_finite': '1', 'rejected_missing_joint': '1',
                'rejected_length_mismatch': '1', 'rejected_bad_quaternion': '1',
                'ticks_dropped_bad_imu': '1'}

    def counted():
        status = h.last_status('reflex_node')
        values = status_values(status) if status else {}
        return all(values.get(k) == v for k, v in expected.items()) \
            and int(values.get('rejected_stale_stamp', 0)) >= 1
    assert h.spin_until(counted, 3.0), status_values(h.last_status('reflex_node'))


def set_remote(h, node_name, name, value):
    """Set a parameter through the node's set_parameters service (over DDS)."""
    service = f'/{node_name}/set_parameters'
    # In two full CI runs a new client never saw this service (15 s), while the
    # module alone, and the same call to another stage just before, were fine:
    # a client whose discovery is stuck is replaced by a fresh one (3 x 5 s).
    for _ in range(3):
        client = h.node.create_client(SetParameters, service)
        if h.spin_until(client.service_is_ready, 5.0):
            break
        h.node.destroy_client(client)
    else:
        pytest.fail(f'{service} not discovered in 3 clients x 5 s')
    try:
        if isinstance(value, list):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                double_array_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        future = client.call_async(SetParameters.Request(
            parameters=[ParameterMsg(name=name, value=pv)]))
        assert h.spin_until(future.done, 5.0)
    finally:
        h.node.destroy_client(client)
    return future.result().results[0]


def test_parameters_rejected_with_reason_and_lqr_recomputed(rig):
    reflex, h = rig
    result = set_remote(h, 'lqr_fallback', 'tau_max', -1.0)
    assert not result.successful
    assert 'tau_max' in result.reason
    assert reflex.lqr.get_parameter('tau_max').value == 20.0
    assert reflex.lqr.config.shared.lipfm.tau_max == 20.0
    result = set_remote(h, 'disturbance_classifier', 'detection.s_clear', 0.5)
    assert not result.successful and 'detection.s_clear' in result.reason
    assert reflex.classifier.get_parameter('detection.s_clear').value == 0.01
    q = [100.0, 20.0, 50.0, 5.0]
    result = set_remote(h, 'lqr_fallback', 'q', q)
    assert result.successful, result.reason
    assert np.array(reflex.lqr.config.gain) == pytest.approx(lqr_gain(h.model, q, 0.05),
                                                             rel=1e-6)
    result = set_remote(h, 'lqr_fallback', 'r', 0.2)
    assert result.successful, result.reason
    assert np.array(reflex.lqr.config.gain) == pytest.approx(lqr_gain(h.model, q, 0.2),
                                                             rel=1e-6)
    # No weight on the pitch: no stabilising gain, refused, the old K kept.
    result = set_remote(h, 'lqr_fallback', 'q', [100.0, 20.0, 0.0, 0.0])
    assert not result.successful and 'q' in result.reason
    assert reflex.lqr.get_parameter('q').value.tolist() == q
    assert np.array(reflex.lqr.config.gain) == pytest.approx(lqr_gain(h.model, q, 0.2),
                                                             rel=1e-6)


def test_one_change_of_the_robot_model_reaches_every_stage(rig):
    """ros2 param set on any of the four nodes: every stage runs the same robot model."""
    reflex, h = rig
    result = set_remote(h, 'primitive_generator', 'trunk_mass', 24.0)
    assert result.successful, result.reason
    for node in reflex.nodes():
        assert node.get_parameter('trunk_mass').value == 24.0, node.get_name()
    assert reflex.parameters.config.model.trunk_mass == 24.0  # the estimator's
    assert reflex.classifier.config.shared.model.trunk_mass == 24.0
    assert reflex.lqr.config.shared.model.trunk_mass == 24.0
    assert reflex.generator.config.shared.model.trunk_mass == 24.0
    # The controller's LIPFM follows the robot model (scale 1 here): M = trunk + 2 legs.
    legs = 2 * (h.model.thigh_mass + h.model.shank_mass)
    for stage in (reflex.classifier, reflex.generator, reflex.lqr):
        assert stage.config.shared.lipfm.mass == pytest.approx(24.0 + legs, rel=1e-12)
    assert reflex.generator._commander_for_tick().params.mass == pytest.approx(24.0 + legs)
    result = set_remote(h, 'reflex_node', 'lipfm.inertia_scale', 1.25)
    assert result.successful, result.reason
    assert {n.get_parameter('lipfm.inertia_scale').value for n in reflex.nodes()} == {1.25}
    assert reflex.lqr.config.shared.lipfm.inertia == pytest.approx(1.25 * h.model.trunk_inertia)
    # A refused value changes no node.
    result = set_remote(h, 'lqr_fallback', 'trunk_mass', -3.0)
    assert not result.successful
    assert {n.get_parameter('trunk_mass').value for n in reflex.nodes()} == {24.0}


def test_start_up_values_are_validated():
    with pytest.raises(InvalidParameterValueException, match='tau_max'):
        ReflexNode(parameter_overrides=[Parameter('tau_max', value=-1.0)])


def test_stale_sensors_give_the_safe_command_then_resume():
    reflex, h = make(sensor_timeout=0.2)
    try:
        q_hip, q_knee = standing_pose(h.model)
        knee = static_knee_effort(h.model, q_hip, q_knee)
        for k in range(5):
            h.tick(k * DT)
        n = len(h.commands)
        assert h.spin_until(lambda: len(h.commands) >= n + 3, 5.0)  # no ticks: watchdog
        for command in h.commands[n:]:
            assert command == pytest.approx([0.0, knee, 0.0, knee], rel=1e-9)
        for name in ('reflex_node', 'lqr_fallback'):
            assert h.spin_until(lambda: h.last_status(name) is not None
                                and h.last_status(name).level == b'\x03', 3.0), name
        h.tick(5 * DT, x=0.002, x_dot=0.01)  # data back
        assert h.spin_until(lambda: h.last_status('lqr_fallback').level == b'\x00', 3.0)
        for k in range(6, 10):
            out = h.tick(k * DT, x=0.002, x_dot=0.01)
            assert len(out) == 1
            assert out[0][0] != pytest.approx(0.0, abs=1e-6)  # LQR again, not the safe 0
    finally:
        h.close()
        for node in reflex.nodes():
            node.destroy_node()


def test_new_push_during_a_primitive_is_replanned_from_its_state(rig):
    reflex, h = rig
    model = h.model
    _, _, omega, phi, _ = lipfm_numbers(model)
    for k in range(3):
        h.tick(k * DT)
    first = {'x': 0.0, 'x_dot': 0.1}
    for k in range(3, 23):  # push 1 at tick 3, its primitive runs
        h.tick(k * DT, **first)
    second = {'x': 0.0, 'x_dot': 0.3}  # an impulsive change no hip torque explains
    t1 = 23 * DT
    out = h.tick(t1, **second)
    assert len(out) == 1
    assert h.spin_until(lambda: len(h.disturbances) == 2 and len(h.plans) >= 2, 3.0)
    v = dict(zip(DISTURBANCE_LABELS, h.disturbances[1].data))
    assert v['stamp [s]'] == pytest.approx(t1)
    assert v['S0 [m/s]'] == pytest.approx(omega * second['x'] + second['x_dot'], rel=1e-9)
    plan = h.plans[-1]
    assert seconds(plan.header.stamp) == pytest.approx(t1)
    times = [seconds(p.time_from_start) for p in plan.points]
    s0 = v['S0 [m/s]']
    e = math.exp
    t_stb = brentq(lambda t: s0 * e(omega * t) - phi * (
        e(omega * t) - 2 * e(0.75 * omega * t) + 2 * e(0.25 * omega * t) - 1), 1e-3, 5.0,
        xtol=1e-12)
    assert times[-1] == pytest.approx(t_stb, abs=2e-9)  # planned from the new state
    for k in range(1, 10):
        out = h.tick(t1 + k * DT, **second)
        assert len(out) == 1
        expected = mean_torque((t_stb / 4, 3 * t_stb / 4, t_stb), 1, 20.0, k * DT, (k + 1) * DT)
        assert -2 * out[0][0] == pytest.approx(expected, abs=1e-6)


def test_one_clock_subscription_serves_all_four_nodes():
    from rosgraph_msgs.msg import Clock
    reflex, h = make(use_sim_time=True)
    try:
        assert reflex.count_subscribers('/clock') == 1  # not one per node
        pub = h.node.create_publisher(Clock, '/clock', 10)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = 123, 456000000
        assert h.spin_until(lambda: pub.get_subscription_count() >= 1, 5.0)
        nodes = reflex.nodes()

        def all_read_it():
            pub.publish(msg)
            return all(n.get_clock().now().nanoseconds == 123456000000 for n in nodes)
        assert h.spin_until(all_read_it, 5.0)
    finally:
        h.close()
        for node in reflex.nodes():
            node.destroy_node()


def test_an_imu_in_another_frame_is_rejected_and_reported(rig):
    """A wrongly configured IMU frame: no tick on its samples, the reason in the diagnostics."""
    reflex, h = rig
    from hip_reflex.nodes.synthetic import sensor_messages
    assert len(h.tick(0.0)) == 1
    joints, imu = sensor_messages(h.model, DT)
    imu.header.frame_id = 'base_link'  # imu.frame_id is imu_link
    assert h.tick(DT, joints=joints, imu=imu, expect_command=False) == []
    assert reflex.sensor_input.estimator.rejection_counts()['wrong_frame'] == 1

    def counted():
        status = h.last_status('reflex_node')
        return status is not None and status_values(status).get('rejected_wrong_frame') == '1'
    assert h.spin_until(counted, 3.0), status_values(h.last_status('reflex_node'))
    assert len(h.tick(2 * DT)) == 1  # its own frame again: ticks


def test_two_robots_in_one_graph_do_not_hear_each_other():
    """/robot1 and /robot2, each a reflex_node: each commands its own robot from its own push."""
    values = {'control_rate': RATE, 'sensor_timeout': 5.0, **NOMINAL_OPEN_LOOP}
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    robots = {ns: ReflexNode(parameter_overrides=overrides, namespace=ns)
              for ns in ('robot1', 'robot2')}
    harnesses = {ns: Harness(r.parameters.config.model, r.nodes(),
                             lambda r=r: r.sensor_input.estimator, namespace=ns)
                 for ns, r in robots.items()}
    try:
        one, two = harnesses['robot1'], harnesses['robot2']
        for k in range(5):
            assert len(one.tick(k * DT)) == 1
        out = one.tick(5 * DT, x=0.005, x_dot=0.2)  # robot1's STB push
        assert len(out) == 1 and out[0][0] == pytest.approx(-10.0)
        assert one.spin_until(lambda: one.disturbances and one.plans, 3.0)
        two.spin_for(0.2)  # anything robot1's graph sent that robot2 could hear arrives now
        assert robots['robot2'].sensor_input.ticks == 0
        assert two.commands == [] and two.disturbances == [] and two.plans == []
        # Robot2 standing, then its own (trunk) push; robot1 hears none of it.
        heard_by_one = (len(one.commands), len(one.disturbances))
        for k in range(5):
            assert len(two.tick(k * DT)) == 1
        out = two.tick(5 * DT, theta_dot=1.0)
        assert len(out) == 1
        assert two.spin_until(lambda: two.disturbances, 3.0)
        one.spin_for(0.2)
        assert (len(one.commands), len(one.disturbances)) == heard_by_one
        assert robots['robot1'].sensor_input.ticks == 6
    finally:
        for h in harnesses.values():
            h.close()
        for r in robots.values():
            for node in r.nodes():
                node.destroy_node()


def assert_safe(command, model):
    """Hips 0 N m, knees the gravity feed-forward of the standing pose."""
    assert command[0] == 0.0 and command[2] == 0.0
    assert command[1] == pytest.approx(static_knee_effort(model, *standing_pose(model)),
                                       rel=0.05)


def test_lifecycle_deactivate_sends_one_safe_command_then_none_and_activate_resumes(rig):
    reflex, h = rig
    assert reflex.active  # autostart (the default): active by itself
    assert all(stage.active for stage in reflex.nodes())  # the stages follow it
    for k in range(3):
        assert len(h.tick(k * DT)) == 1
    before = len(h.commands)
    assert reflex.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    # Standing, only the LQR was commanding: its one safe command.
    assert h.spin_until(lambda: len(h.commands) == before + 1, 3.0)
    h.spin_for(0.2)
    assert len(h.commands) == before + 1
    assert_safe(h.commands[-1], h.model)
    for k in range(3, 8):
        assert h.tick(k * DT, expect_command=False) == []  # inactive: no command
    assert not any(stage.active for stage in reflex.nodes())
    assert reflex.trigger_activate() == TransitionCallbackReturn.SUCCESS
    out = h.tick(8 * DT, x=0.002, x_dot=0.01)
    assert len(out) == 1 and out[0][0] != pytest.approx(0.0, abs=1e-6)  # the LQR again
    assert reflex.generator.mode.name == 'STANDING'


def test_deactivate_during_a_primitive_cancels_it_and_both_writers_end_safe(rig):
    reflex, h = rig
    for k in range(3):
        h.tick(k * DT)
    out = h.tick(3 * DT, x=0.005, x_dot=0.2)  # the paper's STB push: a primitive starts
    assert out and out[-1][0] == pytest.approx(-10.0)
    assert reflex.generator.commanding
    before = len(h.commands)
    assert reflex.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    # Two writers share the topic (DDS orders per writer only): both send it.
    assert h.spin_until(lambda: len(h.commands) == before + 2, 3.0)
    for command in h.commands[-2:]:
        assert_safe(command, h.model)
    assert not reflex.generator.commanding
    assert h.tick(4 * DT, x=0.005, x_dot=0.2, expect_command=False) == []
    assert h.spin_until(lambda: h.active and h.active[-1] is False, 3.0)  # ~/active false


def test_without_autostart_nothing_is_commanded_until_configured_and_activated():
    reflex, h = make(autostart=False)
    try:
        assert not reflex.active
        assert h.tick(0.0, expect_command=False) == []
        assert reflex.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert h.tick(DT, expect_command=False) == []  # inactive
        assert reflex.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert len(h.tick(2 * DT)) == 1
    finally:
        h.close()
        for node in reflex.nodes():
            node.destroy_node()
