"""
The standing law's payload observer (hip_reflex.control.payload) and the Commander's use of it.

Against an independent plant: the LIPFM with a trunk whose CoM is off the hip
(the true CoM ``x_true = x + b0 + d(theta)``, the hold ``-m g d(theta)``,
``d = p_x cos + p_z sin``), integrated here with the saturated LQR on the
observer's correction.  The observer finds the offset, the hold and ``p_z``,
and the robot stands upright; it starts from a robot at rest, is bounded,
restarts after a gap or a torque it did not command, and goes back to its
pre-push estimate on a push.  With the plant's trunk inertia 40 % below the
model the angular momentum it measures is off while the trunk turns: it
still finds the offset when it allows for that (``inertia_ratio_error``).
The Commander and the detector detect on the corrected CoM, and the
primitive commands on top of the hold.  On the
simulated robot (no ROS) a fore/aft payload leans the plain LQR by about
0.75 rad and the observer holds it upright, before and after a push.
"""

import math

from hip_reflex.control.commander import Commander, CommanderConfig, Mode
from hip_reflex.control.control_defaults import IDENTIFIED, tuned_gain
from hip_reflex.control.lqr import integral_eigenvalues, saturated_law
from hip_reflex.control.payload import PayloadConfig, PayloadEstimate
from hip_reflex.errors import InvalidParameter
from hip_reflex.estimation.detector import PushDetector
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.robot_model import RobotModel
import numpy as np
import pytest

MODEL = RobotModel()
PARAMS = MODEL.lipfm_params()
GAIN = tuned_gain(PARAMS)
Q_HIP, Q_KNEE = standing_pose(MODEL)
DT = 0.001
ON = PayloadConfig(enabled=True)


def est(t, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0):
    return EstimatedState(stamp=t, x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot,
                          z=MODEL.com_height, z_dot=0.0, q_hip=Q_HIP, q_knee=Q_KNEE,
                          joint_stamp=t, imu_stamp=t)


def stand(estimate, b0=0.0, p_x=0.0, p_z=0.0, seconds=4.0, theta0=0.0, inertia_scale=1.0):
    """
    Integrate the LIPFM with a payload under the observer's LQR; return the (t, theta, x) log.

    The plant (semi-implicit Euler at 1 kHz, its own equations): ``m z0 x_ddot =
    m g x_true - (tau - hold)``, ``J theta_ddot = tau - hold``, ``hold = -m g
    d(theta)``; the robot starts at rest with its true CoM over the feet.  Its
    ``J`` is ``inertia_scale`` times the model's (the observer keeps the model).
    """
    m, z0, g = PARAMS.mass, PARAMS.com_height, PARAMS.gravity
    inertia = PARAMS.inertia * inertia_scale
    x_true = x_dot = theta_dot = 0.0
    theta = theta0
    log = []
    for k in range(int(round(seconds / DT))):
        d = p_x * math.cos(theta) + p_z * math.sin(theta)
        d_rate = (p_z * math.cos(theta) - p_x * math.sin(theta)) * theta_dot
        x = x_true - b0 - d  # what the estimator reads
        state = est(k * DT, x, x_dot - d_rate, theta, theta_dot)
        estimate.start(state)
        estimate.observe(k * DT, state, PARAMS)
        c = estimate.corrected(state)
        tau = saturated_law(GAIN, c.x, c.x_dot, c.theta, c.theta_dot, PARAMS.tau_max,
                            estimate.hold_at(theta))
        estimate.commanded(tau)
        log.append((k * DT, theta, x_true))
        spin = tau + m * g * d  # the torque that turns the trunk
        x_dot += DT * (g / z0 * x_true - spin / (m * z0))
        theta_dot += DT * spin / inertia
        x_true += DT * x_dot
        theta += DT * theta_dot
    return np.array(log)


@pytest.mark.parametrize('field, value', [('bandwidth', 0.0), ('offset_bandwidth', -1.0),
                                          ('offset_limit', math.nan), ('hold_limit', 1.5),
                                          ('slope_prior', 0.0), ('enabled', 1),
                                          ('inertia_ratio_error', -0.1),
                                          ('inertia_ratio_error', math.inf),
                                          ('rest_start', 'yes'), ('rate_gate', True)])
def test_config_refuses_bad_values_naming_them(field, value):
    with pytest.raises(InvalidParameter, match=field):
        PayloadConfig(**{field: value})
    with pytest.raises(InvalidParameter, match='PayloadConfig'):
        PayloadEstimate('on')


@pytest.mark.parametrize('b0, p_x, p_z, upright', [
    (0.0015, 0.0, 0.0, 3.0), (0.0, 0.0275, 0.0, 3.0), (0.0, -0.0275, 0.0, 3.0),
    (0.0, 0.0, 0.046, 5.0), (0.001, 0.0275, 0.046, 5.0)])
def test_the_robot_stands_upright_over_its_feet_and_the_observer_finds_the_payload(
        b0, p_x, p_z, upright):
    """Upright within 3 s; a CoM above the hip (``p_z``, learnt from the wobble) within 5 s."""
    estimate = PayloadEstimate(ON)
    log = stand(estimate, b0, p_x, p_z, seconds=7.0, theta0=0.02)  # started a little off
    after = log[log[:, 0] >= upright]
    assert np.max(np.abs(after[:, 1])) <= 0.01
    assert np.max(np.abs(after[:, 2])) <= 0.001  # the CoM over the feet
    assert estimate.hold == pytest.approx(-PARAMS.mass * PARAMS.gravity * p_x, abs=0.1)
    assert estimate.offset == pytest.approx(b0 + p_x, abs=2e-4)
    if p_z:
        assert estimate.p_z == pytest.approx(p_z, rel=0.25)  # the trunk wobbled: p_z is told


def test_a_trunk_lighter_in_inertia_than_the_model_stands_when_the_filter_allows_for_it():
    """
    ``J`` 40 % below the model: ``w`` takes ``0.4 J theta_dot / (m z0)`` while the trunk turns.

    With the default ``inertia_ratio_error`` the filter trusts ``w`` less then:
    the robot stays up and finds the offset.  Taken as exact (0) the offset
    follows the leak and the robot falls (this plant has no ground: the pitch
    runs away).
    """
    for p_x in (0.0275, -0.0275):
        estimate = PayloadEstimate(ON)
        log = stand(estimate, p_x=p_x, seconds=7.0, theta0=0.02, inertia_scale=0.6)
        assert np.max(np.abs(log[log[:, 0] >= 3.0, 1])) < 0.1
        assert estimate.offset == pytest.approx(p_x, abs=1e-3)
        exact = PayloadEstimate(PayloadConfig(enabled=True, inertia_ratio_error=0.0))
        log = stand(exact, p_x=p_x, seconds=3.0, theta0=0.02, inertia_scale=0.6)
        assert np.max(np.abs(log[:, 1])) > 1.0


def test_without_the_observer_the_same_payloads_lean_or_fall():
    """The plain LQR (observer off) on the payloads above: the bias is a lean (or a fall)."""
    for b0, p_x, p_z in ((0.0015, 0.0, 0.0), (0.0, 0.0275, 0.0), (0.0, 0.0, 0.046)):
        log = stand(PayloadEstimate(PayloadConfig()), b0, p_x, p_z, seconds=5.0, theta0=0.02)
        assert np.max(np.abs(log[log[:, 0] >= 3.0, 1])) > 0.05


def test_a_first_sample_at_rest_reads_as_the_cm_over_the_feet_and_only_the_first():
    estimate = PayloadEstimate(ON)
    estimate.start(est(0.0, x=-0.02))
    assert estimate.offset == pytest.approx(0.02)
    estimate.start(est(0.1, x=-0.05))  # one start only
    assert estimate.offset == pytest.approx(0.02)
    for state in (est(0.0, x=-0.02, x_dot=0.2), est(0.0, x=-0.02, theta=0.3),
                  est(0.0, x=-0.02, theta_dot=1.0)):  # moving, or not upright: no rest
        moving = PayloadEstimate(ON)
        moving.start(state)
        assert moving.offset == 0.0
    for config in (PayloadConfig(), PayloadConfig(enabled=True, rest_start=False)):
        other = PayloadEstimate(config)
        other.start(est(0.0, x=-0.02))
        assert other.offset == 0.0


def test_the_estimate_is_bounded_and_ignores_what_it_cannot_read():
    cfg = PayloadConfig(enabled=True, offset_limit=0.01, hold_limit=0.2)
    estimate = PayloadEstimate(cfg)
    for k in range(3000):  # a CoM 0.5 m off, and a trunk that will not turn
        estimate.observe(k * DT, est(k * DT, x=0.5), PARAMS)
        estimate.commanded(18.0)
    assert abs(estimate.offset) <= 0.01 + 1e-12
    assert abs(estimate.hold) <= 0.2 * PARAMS.tau_max + 1e-9
    assert abs(estimate.p_z) <= 0.01 + 1e-12
    frozen = (estimate.offset, estimate.hold, estimate.p_z)
    for bad in (est(3.0, x=math.nan), est(3.0, theta=math.inf), est(3.0, theta=0.5)):
        estimate.observe(3.0, bad, PARAMS)  # non-finite, or beyond the pitch gate
        assert (estimate.offset, estimate.hold, estimate.p_z) == frozen
    off = PayloadEstimate(PayloadConfig())
    for k in range(2000):
        off.observe(k * DT, est(k * DT, x=0.01), PARAMS)
        off.commanded(-3.0)
    assert off.corrected(est(0.0, x=0.01)).x == 0.01 and off.hold == 0.0


def test_a_gap_or_a_torque_it_did_not_command_restarts_the_observer_without_a_step():
    """After a gap, the observer takes the measured rates as its start: no jump of the estimate."""
    for interrupt in ('gap', 'none'):
        estimate = PayloadEstimate(ON)
        stand(estimate, 0.0, 0.0275, 0.0, seconds=2.0)
        before = (estimate.offset, estimate.hold)
        if interrupt == 'none':
            estimate.commanded(None)  # the best effort or stale sensors commanded
        t = 2.5 if interrupt == 'gap' else 2.0
        estimate.observe(t, est(t, x=-0.0275, x_dot=0.3, theta_dot=2.0), PARAMS)
        assert (estimate.offset, estimate.hold) == before


def test_a_push_goes_back_to_the_estimate_from_before_it():
    estimate = PayloadEstimate(ON)
    log = stand(estimate, 0.0, 0.0275, 0.0, seconds=2.0)
    learnt = (estimate.offset, estimate.hold)
    t = log[-1, 0]
    for k in range(1, 30):  # the push: rates the payload does not explain, until detected
        estimate.observe(t + k * DT, est(t + k * DT, x=-0.0275 + 0.003 * k * DT, x_dot=0.3,
                                         theta_dot=1.5), PARAMS)
    assert abs(estimate.hold - learnt[1]) > 0.5  # the observer took the push for a payload
    estimate.rewind(t + 0.005)
    assert estimate.offset == pytest.approx(learnt[0], abs=1e-4)
    assert estimate.hold == pytest.approx(learnt[1], abs=0.05)


def test_the_detector_reads_the_corrected_cm_a_biased_robot_at_rest_is_no_push():
    detector = PushDetector(PARAMS)
    for k in range(200):  # the estimate reads the CoM 2 cm aft: S = -0.1 m/s
        assert detector.update(est(k * DT, x=-0.02), offset=0.02) is None
    event = detector.update(est(0.2, x=-0.02, x_dot=0.15), offset=0.02)
    assert event is not None and event.initial.x == pytest.approx(0.0)
    assert event.s0 == pytest.approx(0.15)
    assert PushDetector(PARAMS).update(est(0.0, x=-0.02)) is not None  # uncorrected: a push
    with pytest.raises(ValueError, match='offset'):
        PushDetector(PARAMS).update(est(0.0), offset=math.nan)


def test_the_commander_plans_on_the_corrected_cm_and_commands_on_top_of_the_hold():
    config = CommanderConfig(lqr_gain=GAIN, control_period=DT, controller='open_loop',
                             payload=ON)
    com = Commander(MODEL, config)
    estimate = com._payload
    stand(estimate, 0.0, 0.0275, 0.0, seconds=2.0)  # the Commander's observer, taught
    hold = estimate.hold
    assert hold == pytest.approx(-PARAMS.mass * PARAMS.gravity * 0.0275, abs=0.1)
    detector = PushDetector(PARAMS)
    t = 2.0
    pushed = est(t, x=-0.0275, x_dot=0.15)
    event = detector.update(pushed, com.com_offset_for(pushed))
    assert event is not None and event.initial.x == pytest.approx(0.0, abs=1e-3)
    cmd = com.tick(t, pushed, event)
    assert cmd.mode is Mode.PRIMITIVE
    hold = com.payload[1]  # (the tick observed once more)
    # the plan spends what the hold leaves: its bang is tau_max - |hold|, on top of the hold
    assert abs(cmd.tau - hold) == pytest.approx(PARAMS.tau_max - abs(hold), rel=1e-6)
    assert com.payload == pytest.approx((estimate.offset, hold))
    com.reset()
    assert com.payload == pytest.approx((estimate.offset, hold))  # it is of the robot


def test_tuned_pitch_integral_poles_are_the_documented_ones():
    """Integral action alone with the tuned K: the slowest poles at -0.97 +- 0.57j 1/s."""
    gain = tuned_gain(IDENTIFIED)
    eig = integral_eigenvalues(IDENTIFIED, gain, 0.01 * gain[0])
    slow = sorted(eig, key=lambda e: e.real)[-1]
    assert slow.real == pytest.approx(-0.97, abs=0.01)
    assert abs(slow.imag) == pytest.approx(0.57, abs=0.01)
    assert (integral_eigenvalues(IDENTIFIED, gain, 0.06 * gain[0]).real > 0.0).any()


def payload_loop_eigenvalues(delta):
    """
    Eigenvalues [1/s] of the standing loop at the upright, ``p_z`` estimated off by ``delta``.

    The plant of :func:`stand` about a CoM ``p_z`` above the hip (``p_x = 0``,
    the offset known), states ``(x_true, x_dot_true, theta, theta_dot)``; the
    law corrects the estimator's ``x = x_true - p_z theta`` and its rate with
    the estimate ``p_z + delta`` and adds its hold, ``-m g (p_z + delta)
    theta``.  So ``J theta_ddot = -m g delta theta - K (x_true + delta theta,
    x_dot_true + delta theta_dot, theta, theta_dot)`` and ``m z0 x_ddot_true =
    m g x_true - J theta_ddot``: ``p_z`` itself drops out.
    """
    m, z0, g, inertia = PARAMS.mass, PARAMS.com_height, PARAMS.gravity, PARAMS.inertia
    k_x, k_v, k_t, k_r = GAIN
    pitch = np.array([-k_x, -k_v, -m * g * delta - k_x * delta - k_t, -k_v * delta - k_r])
    pitch /= inertia
    com = np.array([g / z0, 0.0, 0.0, 0.0]) - inertia * pitch / (m * z0)
    return np.linalg.eigvals(np.array([[0.0, 1.0, 0.0, 0.0], com, [0.0, 0.0, 0.0, 1.0], pitch]))


def test_the_tuned_loop_stands_with_p_z_estimated_2_cm_under_to_4_5_cm_over_the_truth():
    """The tolerance the payload module and docs/control.md give (about -2.4 to +4.6 cm)."""
    for delta in (-0.02, 0.0, 0.02, 0.045):
        assert payload_loop_eigenvalues(delta).real.max() < 0.0, delta
    under = payload_loop_eigenvalues(-0.03)  # a real pole: the trunk falls away
    assert max(e.real for e in under if abs(e.imag) < 1e-9) > 0.0
    over = payload_loop_eigenvalues(0.055)  # a pair: it oscillates at about 8 rad/s
    worst = max(over, key=lambda e: e.real)
    assert worst.real > 0.0 and abs(worst.imag) == pytest.approx(8.4, abs=0.5)


def test_the_saturated_law_gives_the_feedback_what_the_hold_leaves_both_ways():
    for bias in (0.0, -6.0, 6.0):
        up = saturated_law(GAIN, 1.0, 0.0, 0.0, 0.0, 20.0, bias)  # a huge error each way
        down = saturated_law(GAIN, -1.0, 0.0, 0.0, 0.0, 20.0, bias)
        assert up - bias == pytest.approx(20.0 - abs(bias))
        assert bias - down == pytest.approx(20.0 - abs(bias))
        assert max(abs(up), abs(down)) <= 20.0


@pytest.mark.sim
def test_a_fore_aft_payload_stands_upright_with_the_observer_and_leans_without():
    """The trunk CoM 3 cm aft, stand 3 s, trunk push (0, 1) rad/s: the lean 3 s after the push."""
    from hip_reflex.eval.evaluation import controller_config, Push, run_episode
    from sim_bridge.config import SimConfig
    from sim_bridge.plant import BipedPlant
    lean = {}
    with BipedPlant(SimConfig(trunk_com_offset_x=-0.03)) as plant:
        for enabled in (False, True):
            r = run_episode(controller_config('closed_loop',
                                              payload=PayloadConfig(enabled=enabled)),
                            Push(), duration=6.01, seed=0, plant=plant,
                            second_push=(3.0, 0.0, 1.0))
            assert not r.fallen
            before = (r.time > 2.5) & (r.time <= 3.0)
            tail = (r.time > 5.5) & (r.time <= 6.0)
            lean[enabled] = (float(np.max(np.abs(r.truth[before, 2]))),
                             float(np.max(np.abs(r.truth[tail, 2]))))
            assert np.max(np.abs(r.truth[tail, 0])) < 0.01  # the CoM over the feet
    assert min(lean[False]) > 0.5
    assert max(lean[True]) < 0.015


def test_the_parameters_reach_the_generator_and_the_standalone_lqr_node():
    """``payload.*`` is shared: both Commanders' configurations carry it."""
    from hip_reflex.nodes.generator_config import generator_config_from, GENERATOR_SPECS
    from hip_reflex.nodes.lqr_node import lqr_config_from, LQR_SPECS
    for enabled in (False, True):
        values = {spec.name: spec.default for spec in GENERATOR_SPECS}
        changed = {'payload.enabled': enabled, 'payload.bandwidth': 5.0,
                   'payload.offset_bandwidth': 2.0, 'payload.inertia_ratio_error': 0.2}
        values.update(changed)
        commander = generator_config_from(values).commander
        assert commander.payload == PayloadConfig(enabled=enabled, bandwidth=5.0,
                                                  offset_bandwidth=2.0, inertia_ratio_error=0.2)
        values = {spec.name: spec.default for spec in LQR_SPECS}
        values.update(changed)
        assert lqr_config_from(values).shared.payload == commander.payload


def test_a_held_sample_is_the_same_tick_not_a_restart():
    """A dropped sample holds the last one (same time): the observer neither steps nor restarts."""
    estimate = PayloadEstimate(ON)
    stand(estimate, 0.0, 0.0275, 0.0, seconds=2.0)
    t = 1.999
    kept = (estimate.offset, estimate.hold, tuple(estimate._v))
    estimate.observe(t, est(t, x=-0.0275, x_dot=0.01, theta_dot=0.05), PARAMS)  # again at t
    assert (estimate.offset, estimate.hold, tuple(estimate._v)) == kept
