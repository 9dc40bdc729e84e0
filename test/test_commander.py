"""Tests of commander: one command per tick, modes, hand-over, re-plan, safety."""

import math

from hip_reflex.control.commander import Command, Commander, CommanderConfig, Mode
from hip_reflex.estimation.detector import PushDetector
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.lipfm import advance_constant_torque, LipfmState
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import HeightGains, joint_efforts
from hip_reflex.planning.primitives import mean_torque
from hip_reflex.planning.solver import solve_primitive
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

MODEL = RobotModel()
PARAMS = MODEL.lipfm_params()
DT = 0.001
Q_HIP, Q_KNEE = standing_pose(MODEL)


def lqr_gain(q=(100.0, 10.0, 50.0, 5.0), r=0.05):
    """K of the LIPFM (paper Eqs. 3-4) from the continuous Riccati equation, independently."""
    w2 = PARAMS.omega ** 2
    a = np.array([[0, 1, 0, 0], [w2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    b = np.array([[0.0], [-1.0 / (PARAMS.mass * PARAMS.com_height)], [0.0],
                  [1.0 / PARAMS.inertia]])
    p = solve_continuous_are(a, b, np.diag(q), np.array([[r]]))
    return tuple((b.T @ p / r).ravel())


GAIN = lqr_gain()
CONFIG = CommanderConfig(lqr_gain=GAIN, control_period=DT, controller='open_loop')


def est(t, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0, joint_stamp=None, imu_stamp=None):
    return EstimatedState(stamp=t, x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot,
                          z=MODEL.com_height, z_dot=0.0, q_hip=Q_HIP, q_knee=Q_KNEE,
                          joint_stamp=t if joint_stamp is None else joint_stamp,
                          imu_stamp=t if imu_stamp is None else imu_stamp)


def from_lipfm(t, s):
    return est(t, s.x, s.x_dot, s.theta, s.theta_dot)


def check_command(cmd):
    assert isinstance(cmd, Command) and isinstance(cmd.mode, Mode)
    assert math.isfinite(cmd.tau) and abs(cmd.tau) <= PARAMS.tau_max
    assert len(cmd.efforts) == 4 and all(math.isfinite(e) for e in cmd.efforts)
    assert abs(cmd.efforts[0]) <= MODEL.hip_joint_limit
    assert abs(cmd.efforts[1]) <= MODEL.knee_torque_limit
    # Hip efforts realise tau (no clipping at the hips: |tau|/2 <= the joint limit).
    assert -(cmd.efforts[0] + cmd.efforts[2]) == pytest.approx(cmd.tau, abs=1e-12)


def test_lqr_gain_stabilises_the_model():
    w2 = PARAMS.omega ** 2
    a = np.array([[0, 1, 0, 0], [w2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    b = np.array([[0.0], [-1.0 / (PARAMS.mass * PARAMS.com_height)], [0.0],
                  [1.0 / PARAMS.inertia]])
    assert np.all(np.linalg.eigvals(a - b @ np.array([GAIN])).real < 0.0)


def test_no_data_is_stale_with_nominal_knee_hold():
    cmd = Commander(MODEL, CONFIG).tick(0.0, None)
    check_command(cmd)
    assert cmd.mode is Mode.STALE and cmd.tau == 0.0 and 'no sensor data' in cmd.reason
    expected = joint_efforts(MODEL, 0.0, 0.0, Q_HIP, Q_KNEE, 0.0, MODEL.com_height, 0.0,
                             gains=HeightGains(0.0, 0.0))
    assert cmd.efforts == pytest.approx(expected)
    assert cmd.efforts[1] < 0.0  # holds the weight


def test_standing_is_saturated_lqr():
    com = Commander(MODEL, CONFIG)
    state = est(1.0, x=0.002, x_dot=-0.01, theta=0.01, theta_dot=0.05)
    cmd = com.tick(1.0, state)
    check_command(cmd)
    expected = -(GAIN[0] * 0.002 + GAIN[1] * -0.01 + GAIN[2] * 0.01 + GAIN[3] * 0.05)
    assert cmd.mode is Mode.STANDING and cmd.tau == pytest.approx(expected)
    big = com.tick(1.001, est(1.001, x=0.3, x_dot=1.0))
    assert big.tau == PARAMS.tau_max  # CoM ahead and moving forward: pitch forward (Eq. 3)


def run_primitive_episode(push, steps, second_push=None, config=CONFIG):
    """Exact LIPFM closed through detector + commander, ZOH torque per tick."""
    det = PushDetector(PARAMS)
    com = Commander(MODEL, config)
    state = LipfmState(0.0, 0.0, 0.0, 0.0)
    commands, events = [], []
    for k in range(steps):
        t = k * DT
        if k == 10:
            state = LipfmState(state.x + push[0], state.x_dot + push[1], state.theta,
                               state.theta_dot + push[2])
        if second_push is not None and k == second_push[0]:
            state = LipfmState(state.x, state.x_dot + second_push[1], state.theta,
                               state.theta_dot)
        measured = from_lipfm(t, state)
        event = det.update(measured)
        if event is not None:
            events.append(event)
        cmd = com.tick(t, measured, event)
        check_command(cmd)
        commands.append(cmd)
        state = advance_constant_torque(state, PARAMS, cmd.tau, DT)
    return state, commands, events


@pytest.mark.parametrize('push', [(0.005, 0.2, 0.0), (0.005, 0.2, 0.5), (0.0, 0.0, 0.5),
                                  (0.0, -0.15, 0.0)])
def test_paper_pushes_recover_on_the_exact_model(push):
    final, commands, events = run_primitive_episode(push, 5000)
    assert len(events) == 1
    modes = [c.mode for c in commands]
    start = modes.index(Mode.PRIMITIVE)
    assert start == 10  # reacts in the tick that sees the push
    end = start + modes[start:].index(Mode.STANDING)
    assert all(m is Mode.STANDING for m in modes[end:])  # one hand-over, no way back
    prim = commands[start].primitive
    assert prim == solve_primitive(events[0].initial, PARAMS)
    # The hand-over happens in the tick after the one in which the primitive ends.
    assert (end - start - 1) * DT <= prim.T < (end - start) * DT + 1e-12
    # While fully inside the primitive, the command is the primitive's torque.
    for k in range(start, end - 1):
        t0 = (k - start) * DT
        assert commands[k].tau == pytest.approx(mean_torque(prim, t0, t0 + DT))
    s_final = PARAMS.omega * final.x + final.x_dot
    assert abs(s_final) < 0.01 and abs(final.theta) < 0.01 and abs(final.theta_dot) < 0.05


def test_primitive_impulse_matches_plan():
    _, commands, _ = run_primitive_episode((0.005, 0.2, 0.0), 2000)
    prim = next(c.primitive for c in commands if c.primitive is not None)
    active = [c for c in commands if c.mode is Mode.PRIMITIVE]
    last = active[-1]
    t_last = last.stamp - last.primitive_start
    lqr_part = (t_last + DT - prim.T) / DT
    impulse = sum(c.tau for c in active[:-1]) * DT
    impulse += (1 - lqr_part) * mean_torque(prim, t_last, prim.T) * DT
    planned = prim.sign * prim.tau_max * prim.T * (1 - 2 * (prim.b - prim.a))
    assert impulse == pytest.approx(planned, abs=1e-9)


def test_new_push_during_primitive_replans_from_current_state():
    final, commands, events = run_primitive_episode((0.005, 0.2, 0.0), 5000,
                                                    second_push=(300, 0.1))
    assert len(events) == 2 and events[1].trigger == 'jump'
    replanned = commands[300]
    assert replanned.mode is Mode.PRIMITIVE
    assert replanned.primitive_start == pytest.approx(0.3)
    assert replanned.primitive == solve_primitive(events[1].initial, PARAMS)
    assert replanned.primitive != commands[299].primitive
    s_final = PARAMS.omega * final.x + final.x_dot
    assert abs(s_final) < 0.01 and abs(final.theta) < 0.01


def test_unrecoverable_push_best_effort_single_bang():
    det = PushDetector(PARAMS)
    com = Commander(MODEL, CONFIG)
    state = est(0.0, x_dot=1.2 * PARAMS.phi)
    event = det.update(state)
    assert not event.recoverable
    cmd = com.tick(0.0, state, event)
    check_command(cmd)
    assert cmd.mode is Mode.UNRECOVERABLE and cmd.step_required
    assert cmd.tau == PARAMS.tau_max  # towards capture: tau = sgn(S) tau_max
    assert 'step required' in cmd.reason
    neg = com.tick(0.001, est(0.001, x_dot=-0.6))
    assert neg.tau == -PARAMS.tau_max and neg.step_required
    # Captured: back to the LQR.
    back = com.tick(0.002, est(0.002, x_dot=0.001))
    assert back.mode is Mode.STANDING and not back.step_required


def test_no_admissible_primitive_is_unrecoverable():
    config = CommanderConfig(lqr_gain=GAIN, theta_max=0.01, controller='open_loop')
    det = PushDetector(PARAMS)
    com = Commander(MODEL, config)
    state = est(0.0, x=0.005, x_dot=0.2)
    event = det.update(state)
    assert event.recoverable
    cmd = com.tick(0.0, state, event)
    assert cmd.mode is Mode.UNRECOVERABLE and 'pitch_limit' in cmd.reason
    assert cmd.tau == PARAMS.tau_max


def test_headroom_plans_with_less_torque():
    config = CommanderConfig(lqr_gain=GAIN, torque_headroom=0.8, controller='open_loop')
    com = Commander(MODEL, config)
    det = PushDetector(PARAMS)
    state = est(0.0, x=0.005, x_dot=0.2)
    cmd = com.tick(0.0, state, det.update(state))
    assert cmd.mode is Mode.PRIMITIVE
    assert cmd.primitive.tau_max == pytest.approx(0.8 * PARAMS.tau_max)
    assert abs(cmd.tau) == pytest.approx(0.8 * PARAMS.tau_max)


def test_stale_sensors_mid_primitive_then_resume():
    det = PushDetector(PARAMS)
    com = Commander(MODEL, CONFIG)
    pushed = est(0.0, x=0.005, x_dot=0.2, theta=0.05)
    assert com.tick(0.0, pushed, det.update(pushed)).mode is Mode.PRIMITIVE
    # The IMU stops; joints keep coming.
    late = est(0.1, x=0.01, x_dot=0.1, theta=0.05, imu_stamp=0.0)
    cmd = com.tick(0.1, late)
    check_command(cmd)
    assert cmd.mode is Mode.STALE and cmd.tau == 0.0 and 'IMU age' in cmd.reason
    hold = joint_efforts(MODEL, 0.0, late.theta, late.q_hip, late.q_knee, late.x, late.z,
                         late.z_dot, gains=HeightGains(0.0, 0.0))
    assert cmd.efforts == pytest.approx(hold)
    fresh = est(0.2, x=0.001)
    resumed = com.tick(0.2, fresh)
    assert resumed.mode is Mode.STANDING  # the old primitive is dropped
    assert resumed.tau == pytest.approx(com.lqr_torque(fresh))


def test_event_at_startup_without_data_is_ignored_safely():
    cmd = Commander(MODEL, CONFIG).tick(5.0, est(0.0))
    assert cmd.mode is Mode.STALE


def test_non_finite_now_raises():
    with pytest.raises(ValueError, match='now'):
        Commander(MODEL, CONFIG).tick(math.nan, None)


def test_gain_matrix_accepted():
    config = CommanderConfig(lqr_gain=np.array([GAIN]))
    assert config.lqr_gain == pytest.approx(GAIN)


@pytest.mark.parametrize('kwargs, name', [
    ({'lqr_gain': (1.0, 2.0)}, 'lqr_gain'),
    ({'lqr_gain': 'abcd'}, 'lqr_gain'),
    ({'lqr_gain': (1.0, 2.0, math.nan, 0.0)}, 'lqr_gain'),
    ({'control_period': 0.0}, 'control_period'),
    ({'sensor_timeout': -1.0}, 'sensor_timeout'),
    ({'torque_headroom': 1.5}, 'torque_headroom'),
    ({'theta_max': -0.1}, 'theta_max'),
])
def test_config_validation(kwargs, name):
    args = {'lqr_gain': GAIN}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        CommanderConfig(**args)


finite = st.floats(-1e3, 1e3)
weird = st.one_of(finite, st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300]))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(weird, weird, weird, weird, weird, st.booleans(), st.floats(0, 0.2)),
                min_size=1, max_size=30))
def test_fuzz_output_always_finite_and_within_limits(ticks):
    det = PushDetector(PARAMS)
    com = Commander(MODEL, CONFIG)
    t = 0.0
    for x, x_dot, theta, theta_dot, z, drop, gap in ticks:
        t += DT + gap
        state = None if drop else EstimatedState(
            stamp=t, x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot, z=z, z_dot=0.0,
            q_hip=Q_HIP, q_knee=Q_KNEE, joint_stamp=t, imu_stamp=t)
        event = None
        if state is not None and all(math.isfinite(v) for v in (x, x_dot, theta, theta_dot)):
            event = det.update(state)
        cmd = com.tick(t, state, event)
        assert math.isfinite(cmd.tau) and abs(cmd.tau) <= PARAMS.tau_max
        assert all(math.isfinite(e) for e in cmd.efforts)
        assert abs(cmd.efforts[0]) <= MODEL.hip_joint_limit
        assert abs(cmd.efforts[1]) <= MODEL.knee_torque_limit
        assert cmd.step_required == (cmd.mode is Mode.UNRECOVERABLE)


# Closed loop on the simulated robot (sim_bridge.plant, PyBullet, SEA actuators) ----------

def run_sim(seconds, reset=None, impulse=None, dropout=None):
    """
    Plant -> Estimator -> PushDetector -> Commander -> plant, 1 kHz, no ROS.

    ``dropout = (t0, t1)``: no sensor samples reach the estimator in [t0, t1).
    """
    pytest.importorskip('pybullet')
    from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
    from sim_bridge.plant import BipedPlant
    plant = BipedPlant()
    try:
        obs = plant.reset(**(reset or {}))
        estimator = Estimator(MODEL)
        detector = PushDetector(PARAMS)
        commander = Commander(MODEL, CONFIG)
        log = []
        for k in range(int(round(seconds / plant.time_step))):
            if impulse is not None and k == 100:
                plant.apply_impulse(**impulse)
                obs = plant.observe()
            j, imu = obs.joints, obs.imu
            if dropout is None or not dropout[0] <= obs.time < dropout[1]:
                assert estimator.update_joints(JointSample(obs.time, j.names, j.position,
                                                           j.velocity, j.effort))
                assert estimator.update_imu(ImuSample(obs.time, imu.orientation_xyzw,
                                                      imu.angular_velocity_body,
                                                      imu.linear_acceleration_body))
            state = estimator.state
            event = detector.update(state)
            cmd = commander.tick(obs.time, state, event)
            check_command(cmd)
            truth = obs.truth
            log.append((obs.time, cmd, event, truth, state))
            if truth.fallen:
                break
            obs = plant.step(cmd.efforts)
        return log
    finally:
        plant.close()


def recovered_at(log):
    """First time from which the recovery test holds on the ground truth."""
    since = None
    for t, _, _, truth, _ in log:
        s = PARAMS.omega * (truth.com_position_world[0] - truth.foot_position_world[0]) \
            + truth.com_velocity_world[0]
        ok = abs(s) < 0.01 and abs(truth.trunk_pitch) < 0.01 and abs(truth.trunk_pitch_rate) < 0.05
        since = (since if since is not None else t) if ok else None
    return since


def test_sim_standing_estimate_matches_truth_and_height_is_held():
    log = run_sim(1.0)
    assert not log[-1][3].fallen and len(log) == 1000
    assert all(cmd.mode is Mode.STANDING for _, cmd, _, _, _ in log)
    assert all(event is None for _, _, event, _, _ in log)
    for _, _, _, truth, state in log:
        x_true = truth.com_position_world[0] - truth.foot_position_world[0]
        assert state.x == pytest.approx(x_true, abs=1e-4)
        assert state.z == pytest.approx(truth.com_position_world[2], abs=1e-3)
        assert state.theta == pytest.approx(truth.trunk_pitch, abs=1e-4)
        assert abs(state.z - MODEL.com_height) < 1e-3


@pytest.mark.parametrize('name, reset, impulse, case', [
    ('small push', None, {'delta_x_dot': 0.05}, 2),
    ('ATB pitch', {'theta': 0.75}, None, None),
])
def test_sim_small_push_and_trunk_pitch_recovered(name, reset, impulse, case):
    log = run_sim(3.0, reset=reset, impulse=impulse)
    assert not log[-1][3].fallen, name
    events = [event for _, _, event, _, _ in log if event is not None]
    assert len(events) == 1
    if case is not None:
        assert events[0].case == case and events[0].kind == 'STB'
        assert events[0].s0 <= 0.15 * PARAMS.phi
    else:
        assert events[0].kind in ('ATB', 'UTB')
    modes = [cmd.mode for _, cmd, _, _, _ in log]
    start = modes.index(Mode.PRIMITIVE)
    end = start + modes[start:].index(Mode.STANDING)
    assert all(m is Mode.STANDING for m in modes[end:])
    assert recovered_at(log) is not None and recovered_at(log) < 3.0
    # The estimated x_dot is the world CoM velocity (rolling foot), as in the ground truth.
    errors = [state.x_dot - truth.com_velocity_world[0] for _, _, _, truth, state in log]
    assert float(np.sqrt(np.mean(np.square(errors)))) < 5e-4  # without the rolling term ~2e-3


def test_sim_sensor_dropout_safe_command_keeps_the_robot_up():
    log = run_sim(1.5, dropout=(0.5, 0.8))
    assert not log[-1][3].fallen and len(log) == 1500
    modes = [cmd.mode for _, cmd, _, _, _ in log]
    stale = [k for k, m in enumerate(modes) if m is Mode.STALE]
    # Stale from the first tick whose age of the last sample (tick 499) exceeds the
    # timeout to the end of the dropout.
    times = [t for t, _, _, _, _ in log]
    first = next(k for k in range(500, 800) if times[k] - times[499] > CONFIG.sensor_timeout)
    assert 548 <= first <= 551 and stale[0] == first
    assert stale[-1] == 799 and len(stale) == stale[-1] - stale[0] + 1
    assert all(log[k][1].tau == 0.0 for k in stale)
    assert all(m is Mode.STANDING for m in modes[800:])
    assert abs(log[-1][3].com_position_world[2] - MODEL.com_height) < 1e-3


# Controller selection --------------------------------------------------------------------

def test_unknown_controller_is_rejected_by_name():
    with pytest.raises(ValueError, match="controller must be one of .*got 'fuzzy'"):
        CommanderConfig(lqr_gain=GAIN, controller='fuzzy')
    with pytest.raises(ValueError, match='closed_loop must be a ClosedLoopConfig'):
        CommanderConfig(lqr_gain=GAIN, closed_loop={'replan_period': 0.01})


def test_lqr_controller_ignores_pushes():
    config = CommanderConfig(lqr_gain=GAIN, control_period=DT, controller='lqr')
    final, commands, events = run_primitive_episode((0.005, 0.2, 0.0), 3000, config=config)
    assert len(events) == 1
    assert all(c.mode is Mode.STANDING for c in commands)
    assert 'LQR only' in commands[10].reason


def test_pratt_controller_plays_the_single_bang():
    config = CommanderConfig(lqr_gain=GAIN, control_period=DT, controller='pratt')
    final, commands, events = run_primitive_episode((0.005, 0.2, 0.0), 3000, config=config)
    prim = commands[10].primitive
    assert commands[10].mode is Mode.PRIMITIVE and prim.kind == 'PRATT'
    assert prim == solve_primitive(events[0].initial, PARAMS, 'PRATT')


@pytest.mark.parametrize('controller', ['closed_loop', 'tracking', 'replan'])
def test_closed_loop_controllers_recover_on_the_exact_model_and_hand_over_once(controller):
    config = CommanderConfig(lqr_gain=GAIN, control_period=DT, controller=controller,
                             torque_headroom=0.85, theta_max=1.25)
    final, commands, events = run_primitive_episode((0.005, 0.2, 0.5), 4000, config=config)
    assert len(events) == 1
    modes = [c.mode for c in commands]
    start = modes.index(Mode.PRIMITIVE)
    end = start + modes[start:].index(Mode.STANDING)
    assert start == 10 and all(m is Mode.STANDING for m in modes[end:])
    s = PARAMS.omega * final.x + final.x_dot
    assert abs(s) < 0.01 and abs(final.theta) < 0.01 and abs(final.theta_dot) < 0.05


def test_the_tick_period_is_measured_not_assumed():
    com = Commander(MODEL, CONFIG, PARAMS)
    assert com.tick_period == DT
    for k in range(200):  # the robot ticks at 400 Hz, not the configured 1 kHz
        com.tick(k * 0.0025, est(k * 0.0025))
    assert com.tick_period == pytest.approx(0.0025, rel=1e-9)
    # A single gap does not move it (the median of the recent intervals).
    com.tick(200 * 0.0025 + 1.0, est(200 * 0.0025 + 1.0))
    assert com.tick_period == pytest.approx(0.0025, rel=1e-9)


def test_the_open_loop_primitive_is_averaged_over_the_measured_period():
    # Ticks every 2 ms: each command is the primitive's mean over the 2 ms it is held.
    period = 2 * DT
    com = Commander(MODEL, CONFIG, PARAMS)
    for k in range(100):
        com.tick(k * period, est(k * period))
    t_push = 100 * period
    detector = PushDetector(PARAMS)
    state = est(t_push, x=0.005, x_dot=0.2)
    for _ in range(3):
        event = detector.update(state)
        if event is not None:
            break
    assert event is not None
    cmd = com.tick(t_push, state, event)
    prim = cmd.primitive
    for k in range(1, 11):  # the open-loop primitive ignores the state
        later = com.tick(t_push + k * period, est(t_push + k * period, x=0.005, x_dot=0.2))
    t0 = 10 * period
    assert com.tick_period == pytest.approx(period, rel=1e-9)
    assert later.tau == pytest.approx(mean_torque(prim, t0, t0 + com.tick_period))
