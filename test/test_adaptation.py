"""Tests of adaptation and its use by the Commander (model error)."""

import math

from hip_reflex.control.commander import Commander, CommanderConfig, Mode
from hip_reflex.control.control_defaults import IDENTIFIED, lqr_gain, tuned_gain, TUNED_Q, TUNED_R
from hip_reflex.errors import InvalidParameter
from hip_reflex.estimation.adaptation import AdaptationConfig, TorqueGainIdentifier
from hip_reflex.estimation.detector import DisturbanceEvent
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.lipfm import LipfmState
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.planning.solver import solve_primitive
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_are

DT = 0.001  # [s]
A0 = 1.0 / (IDENTIFIED.mass * IDENTIFIED.com_height)
C0 = 1.0 / IDENTIFIED.inertia
W0 = IDENTIFIED.omega ** 2


def plant_log(a, c, w2, lag_ticks=4, seconds=4.0, level=15.0, period=0.3, seed=0,
              gyro_noise=0.0):
    """
    Log ``(stamp, state, tau_cmd)`` of a true LIPFM ``(a, c, omega^2)`` driven by square bangs.

    Independent of the identifier: exact zero-order-hold steps (``scipy.linalg.expm``),
    the command applied ``lag_ticks`` late, plus a soft LQR of the true plant
    (``scipy.linalg.solve_continuous_are``) keeping it up, so that the command
    is the bang plus a slowly varying feedback.
    """
    a_mat = np.array([[0, 1, 0, 0], [w2, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    b_vec = np.array([0.0, -a, 0.0, c])
    p = solve_continuous_are(a_mat, b_vec[:, None], np.diag([1e-2, 1e-3, 1e-4, 1e-5]),
                             np.array([[1.0]]))
    gain = b_vec @ p
    big = expm(np.block([[a_mat, b_vec[:, None]], [np.zeros((1, 5))]]) * DT)
    f, g = big[:4, :4], big[:4, 4]
    rng = np.random.default_rng(seed)
    s = np.zeros(4)
    pending = [0.0] * lag_ticks
    out = []
    for k in range(int(seconds / DT)):
        t = k * DT
        bang = level if (t // period) % 2 == 0 else -level
        tau = bang - gain @ s
        measured = s.copy()
        measured[3] += rng.normal(0.0, gyro_noise) if gyro_noise else 0.0
        out.append((t, tuple(measured), tau))
        pending.append(tau)
        s = f @ s + g * pending.pop(0)
    assert np.all(np.abs(s) < 10.0), 'the synthetic plant must stay bounded'
    return out


def identify(log, config=AdaptationConfig()):
    ident = TorqueGainIdentifier(IDENTIFIED, config)
    for stamp, state, tau in log:
        ident.update(stamp, state, tau)
    return ident


@settings(max_examples=12, deadline=None)
@given(ra=st.floats(0.7, 1.4), rc=st.floats(0.7, 1.4), rw=st.floats(0.8, 1.2),
       lag=st.integers(1, 9))
def test_identifies_the_true_gains_within_a_few_percent(ra, rc, rw, lag):
    config = AdaptationConfig(prior_samples=1e-3)  # the data alone (prior: its own test)
    ident = identify(plant_log(ra * A0, rc * C0, rw * W0, lag_ticks=lag), config)
    assert ident.samples >= 40
    got_a, got_c, _ = ident.ratios
    # The documented accuracy (module docstring): the part of the true lag that
    # config.lag misses biases the torque integral by at most constancy times
    # that part, over |tau_bar| W (level 15 N m here; the feedback shrinks the mean
    # torque of some windows to ~5 N m, hence the factor 3).
    missed = abs(lag * DT - config.lag)
    rel = 0.005 + 3.0 * config.constancy * missed / (15.0 * config.window)
    assert got_a == pytest.approx(ra, rel=rel)
    assert got_c == pytest.approx(rc, rel=rel)


def test_known_lag_identifies_exactly():
    ident = identify(plant_log(1.25 * A0, 0.8 * C0, 0.9 * W0, lag_ticks=5),
                     AdaptationConfig(prior_samples=1e-3))
    assert ident.ratios == pytest.approx((1.25, 0.8, 0.9), rel=2e-3)


def test_the_prior_pulls_towards_nominal_and_fades_with_data():
    log = plant_log(1.25 * A0, 0.8 * C0, W0, lag_ticks=5)
    short, strong = identify(log[:300]), identify(log, AdaptationConfig(prior_samples=20.0))
    full = identify(log)
    for ident in (short, strong, full):
        assert 1.0 < ident.ratios[0] < 1.25 and 0.8 < ident.ratios[1] < 1.0
    assert full.ratios[0] > short.ratios[0] and full.ratios[0] > strong.ratios[0]
    assert full.ratios[1] < short.ratios[1] and full.ratios[1] < strong.ratios[1]


def test_noisy_gyro_still_identifies_the_pitch_gain():
    ident = identify(plant_log(A0, 1.25 * C0, W0, gyro_noise=0.01),
                     AdaptationConfig(prior_samples=1e-3))
    assert ident.ratios[1] == pytest.approx(1.25, rel=0.05)


def test_standard_errors_measure_the_scatter_of_the_fit():
    exact = identify(plant_log(1.2 * A0, 0.9 * C0, W0, lag_ticks=5),
                     AdaptationConfig(prior_samples=1e-3))
    sigma_a, sigma_c = exact.standard_errors
    assert sigma_a < 1e-3 and sigma_c < 1e-3  # a perfect fit: no residual
    noisy = identify(plant_log(A0, 1.15 * C0, W0, gyro_noise=0.02),
                     AdaptationConfig(prior_samples=1e-3))
    sigma_c = noisy.standard_errors[1]
    assert 1e-3 < sigma_c < 0.05
    assert abs(noisy.ratios[1] - 1.15) < 3.0 * sigma_c + 0.01


def test_no_standard_error_before_three_windows():
    config = AdaptationConfig()
    ident = TorqueGainIdentifier(IDENTIFIED, config)
    for stamp, state, tau in plant_log(0.6 * A0, 0.6 * C0, W0):
        ident.update(stamp, state, tau)
        if ident.samples == 2:
            break
    assert ident.samples == 2 and ident.departure > 0.1
    assert ident.standard_errors == (math.inf, math.inf)


def test_without_excitation_the_estimate_stays_nominal():
    ident = identify(plant_log(1.3 * A0, 1.3 * C0, W0, level=1.0))
    assert ident.samples == 0
    assert ident.ratios == (1.0, 1.0, 1.0)
    assert ident.params() is IDENTIFIED
    assert ident.departure == 0.0


def test_estimate_is_clamped_to_the_bounds():
    config = AdaptationConfig(bounds=(0.8, 1.2), prior_samples=0.1)
    ident = identify(plant_log(1.6 * A0, 0.5 * C0, W0), config)
    assert ident.ratios[0] == pytest.approx(1.2)
    assert ident.ratios[1] == pytest.approx(0.8)


def test_params_keep_the_nominal_omega_and_invert_the_gains():
    ident = identify(plant_log(1.2 * A0, 0.9 * C0, 1.1 * W0))
    p = ident.params()
    assert p.omega == IDENTIFIED.omega
    assert 1.0 / (p.mass * p.com_height) == pytest.approx(ident.torque_gain)
    assert 1.0 / p.inertia == pytest.approx(ident.pitch_gain)
    assert p.tau_max == IDENTIFIED.tau_max


def test_forgetting_follows_a_changed_robot():
    config = AdaptationConfig(forget_time=0.5, prior_samples=1e-3)
    ident = TorqueGainIdentifier(IDENTIFIED, config)
    for stamp, state, tau in plant_log(A0, 0.8 * C0, W0, seconds=3.0):
        ident.update(stamp, state, tau)
    assert ident.ratios[1] == pytest.approx(0.8, rel=0.04)
    for stamp, state, tau in plant_log(A0, 1.2 * C0, W0, seconds=3.0):
        ident.update(stamp + 3.0, state, tau)
    assert ident.ratios[1] == pytest.approx(1.2, rel=0.05)


def test_disabled_identifier_never_fits():
    ident = identify(plant_log(1.3 * A0, 1.3 * C0, W0), AdaptationConfig(enabled=False))
    assert ident.samples == 0


def test_bad_samples_are_ignored_and_change_nothing():
    ident = identify(plant_log(1.2 * A0, 1.2 * C0, W0))
    before = (ident.ratios, ident.samples)
    assert ident.update(100.0, (math.nan, 0.0, 0.0, 0.0), 10.0) is False
    assert ident.update(101.0, (0.0, 0.0, 0.0, 0.0), math.inf) is False
    assert ident.update(1.0, (0.0, 0.0, 0.0, 0.0), 10.0) is False  # stamp went back
    assert (ident.ratios, ident.samples) == before


@pytest.mark.parametrize('field, value', [
    ('window', 0.0), ('window', -1.0), ('constancy', math.nan), ('min_torque', 0.0),
    ('prior_samples', -1.0), ('forget_time', math.inf), ('settle', -0.1),
    ('model_tolerance', 0.0), ('lag', -0.001), ('enabled', 1), ('bounds', (1.2, 2.0)),
    ('bounds', (0.5,)), ('bounds', 'wide')])
def test_config_rejects_bad_values_naming_them(field, value):
    with pytest.raises(InvalidParameter, match=field):
        AdaptationConfig(**{field: value})


def test_lag_beyond_settle_is_refused():
    with pytest.raises(InvalidParameter, match='lag'):
        AdaptationConfig(lag=0.02, settle=0.01)


def test_identifier_rejects_bad_arguments():
    with pytest.raises(InvalidParameter, match='nominal'):
        TorqueGainIdentifier('robot')
    with pytest.raises(InvalidParameter, match='config'):
        TorqueGainIdentifier(IDENTIFIED, {'window': 0.03})


# --------------------------------------------------------------------------- Commander
MODEL = RobotModel()
Q_HIP, Q_KNEE = standing_pose(MODEL)


def estimate(t, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0):
    return EstimatedState(stamp=t, x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot,
                          z=MODEL.com_height, z_dot=0.0, q_hip=Q_HIP, q_knee=Q_KNEE,
                          joint_stamp=t, imu_stamp=t)


def adaptive_commander(controller='closed_loop', **adaptation):
    config = CommanderConfig(lqr_gain=tuned_gain(), controller=controller, theta_max=1.25,
                             mu=0.8, torque_headroom=0.85,
                             adaptation=AdaptationConfig(**adaptation),
                             lqr_weights=(TUNED_Q, TUNED_R))
    return Commander(MODEL, config, IDENTIFIED)


def push_event(t, x_dot=0.15):
    initial = LipfmState(0.0, x_dot, 0.0, 0.0)
    return DisturbanceEvent(stamp=t, state=None, initial=initial,
                            s0=x_dot, case=2, kind='STB', sign=1, recoverable=True,
                            margin=0.5, trigger='test', classification=None)


def feed(commander, ratio_a, ratio_c, start=0.0):
    """Feed the Commander's identifier the response of a robot off by these ratios."""
    log = plant_log(ratio_a * A0, ratio_c * C0, W0)
    for stamp, state, tau in log:
        commander.identifier.update(start + stamp, state, tau)
    commander._adapt()
    return start + log[-1][0]


def test_commander_keeps_the_configured_model_within_the_tolerance():
    com = adaptive_commander()
    feed(com, 1.03, 0.97)
    assert com.identifier.samples > 0 and com.identifier.departure < 0.05
    assert com.model_trusted
    assert com.gain == tuned_gain() and com.params is IDENTIFIED


def test_commander_redesigns_the_lqr_beyond_the_tolerance():
    com = adaptive_commander()
    feed(com, 1.25, 0.85)
    assert not com.model_trusted
    used = (1.0 / (com.params.mass * com.params.com_height * A0),
            1.0 / (com.params.inertia * C0))
    # re-designed from the identified model (applied in min_change steps)
    assert used == pytest.approx(com.identifier.ratios[:2], abs=com.identifier.config.min_change)
    expected = lqr_gain(com.params, TUNED_Q, TUNED_R)
    assert com.gain == pytest.approx(expected)
    assert com.gain[0] != pytest.approx(tuned_gain()[0], rel=1e-2)
    tau = com.tick(10.0, estimate(10.0, x=0.001)).tau
    assert tau == pytest.approx(-expected[0] * 0.001)


def test_commander_plans_no_primitive_when_the_model_is_off():
    com = adaptive_commander()
    t = feed(com, 0.8, 1.0)
    assert not com.model_trusted
    cmd = com.tick(t + 0.01, estimate(t + 0.01, x_dot=0.15), push_event(t + 0.01))
    assert cmd.mode is Mode.STANDING
    assert 'off by' in cmd.reason and 'LQR only' in cmd.reason


def test_commander_drops_a_running_primitive_when_the_model_turns_out_off():
    com = adaptive_commander()
    t = feed(com, 1.0, 1.0) + 0.01  # a warm identifier: no cold-start wait
    assert com.model_trusted
    cmd = com.tick(t, estimate(t, x_dot=0.15), push_event(t))
    assert cmd.mode is Mode.PRIMITIVE
    t = feed(com, 1.0, 0.7, start=t + 0.01)
    assert com.mode is Mode.STANDING and not com.model_trusted
    cmd = com.tick(t + 0.01, estimate(t + 0.01, x_dot=0.15))
    assert cmd.mode is Mode.STANDING
    assert 'primitive dropped' in cmd.reason or 'off by' in com.tick(
        t + 0.02, estimate(t + 0.02, x_dot=0.15), push_event(t + 0.02)).reason
    assert abs(cmd.tau) <= IDENTIFIED.tau_max


def test_cold_start_answers_the_first_push_with_the_lqr_then_plans_from_the_state_then():
    com = adaptive_commander(cold_samples=2, cold_wait=0.03)
    cmd = com.tick(0.0, estimate(0.0, x_dot=0.15), push_event(0.0))
    assert cmd.mode is Mode.STANDING and 'cold start' in cmd.reason
    assert cmd.tau == pytest.approx(com.lqr_torque(estimate(0.0, x_dot=0.15)))
    # cold_wait is shorter than the first window (window + settle): no fit, the
    # wait ends at cold_wait and the plan starts from the state then.
    for k in range(1, 30):
        cmd = com.tick(k * DT, estimate(k * DT, x_dot=0.12))
        assert cmd.mode is Mode.STANDING
    assert com.identifier.samples == 0
    cmd = com.tick(0.03, estimate(0.03, x=0.004, x_dot=0.12))
    assert cmd.mode is Mode.PRIMITIVE
    assert cmd.primitive_start == pytest.approx(0.03)
    expected = solve_primitive(LipfmState(0.004, 0.12, 0.0, 0.0), com._plan_params, 'UTB',
                               theta_max=1.25, mu=0.8)
    assert cmd.primitive.T == pytest.approx(expected.T, rel=1e-6)


def test_no_cold_start_wait_when_disabled():
    com = adaptive_commander(cold_samples=0)
    cmd = com.tick(0.0, estimate(0.0, x_dot=0.15), push_event(0.0))
    assert cmd.mode is Mode.PRIMITIVE


def test_commander_without_adaptation_has_no_identifier():
    config = CommanderConfig(lqr_gain=tuned_gain())
    com = Commander(MODEL, config, IDENTIFIED)
    assert com.identifier is None and com.model_trusted
    assert com.gain == pytest.approx(tuned_gain())


def test_shared_identifier_outlives_a_rebuilt_commander():
    first = adaptive_commander()
    feed(first, 0.8, 1.0)
    config = CommanderConfig(lqr_gain=tuned_gain(), adaptation=AdaptationConfig(),
                             lqr_weights=(TUNED_Q, TUNED_R))
    second = Commander(MODEL, config, IDENTIFIED, identifier=first.identifier)
    assert not second.model_trusted
    assert second.gain == pytest.approx(first.gain)


def test_commander_config_refuses_bad_adaptation_settings():
    with pytest.raises(ValueError, match='adaptation'):
        CommanderConfig(lqr_gain=tuned_gain(), adaptation={'enabled': True})
    with pytest.raises(ValueError, match='lqr_weights'):
        CommanderConfig(lqr_gain=tuned_gain(), lqr_weights=((1.0, 2.0), 1.0))
    with pytest.raises(InvalidParameter, match='cold_samples'):
        AdaptationConfig(cold_samples=-1)
    with pytest.raises(TypeError, match='identifier'):
        Commander(MODEL, CommanderConfig(lqr_gain=tuned_gain()), IDENTIFIED, identifier=3)


def test_thin_evidence_judges_only_a_large_departure():
    # A robot 30 % off in both gains, seen through one short bang only: a few
    # windows, far below min_excitation windows of full torque.
    log = plant_log(1.3 * A0, 1.3 * C0, W0, seconds=0.12, level=12.0)
    ident = identify(log)
    assert 3 <= ident.samples and ident.excitation < ident.config.min_excitation
    departure = ident.departure
    assert departure > 0.08  # the estimate moved (the prior holds it back)
    # On thin evidence a departure counts in full once it exceeds early_tolerance ...
    early = identify(log, AdaptationConfig(early_tolerance=0.08))
    assert early.significant_departure == pytest.approx(departure)
    # ... and not at all below it, whatever model_tolerance says.
    assert identify(log, AdaptationConfig(early_tolerance=0.5)).significant_departure == 0.0
    # A robot 7 % off, as the nominal robot's first windows can read, is no evidence.
    small = identify(plant_log(1.07 * A0, C0, W0, seconds=0.12, level=12.0))
    assert small.excitation < small.config.min_excitation
    assert small.significant_departure == 0.0
    # Without the evidence rules the 30 % robot counts at once, at any tolerance.
    strict = identify(log, AdaptationConfig(min_excitation=0.0, significance=0.0,
                                            early_tolerance=0.5))
    assert strict.significant_departure == pytest.approx(strict.departure)


def test_a_departure_within_its_scatter_is_not_significant():
    ident = identify(plant_log(1.2 * A0, C0, W0))
    assert ident.excitation >= ident.config.min_excitation
    ratio_a = ident.ratios[0]
    sigma_a = ident.standard_errors[0]
    expected = max(0.0, abs(ratio_a - 1.0) - 2.0 * sigma_a, abs(ident.ratios[1] - 1.0)
                   - 2.0 * ident.standard_errors[1])
    assert ident.significant_departure == pytest.approx(expected)
    assert ident.significant_departure > 0.05  # 20 % off: well beyond the scatter
    lenient = identify(plant_log(1.2 * A0, C0, W0), AdaptationConfig(significance=1e3))
    assert lenient.significant_departure == 0.0


def test_the_gate_ignores_windows_away_from_the_standing_height():
    com = adaptive_commander()
    low = MODEL.com_height - 2.0 * com.identifier.config.height_band
    for k in range(400):  # a sagging robot under full torque: never fitted
        t = k * DT
        state = EstimatedState(stamp=t, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0, z=low,
                               z_dot=0.0, q_hip=Q_HIP, q_knee=Q_KNEE, joint_stamp=t,
                               imu_stamp=t)
        com.tick(t, state)
    assert com.identifier.samples == 0 and com.model_trusted


def test_no_window_is_fitted_while_a_detected_push_acts():
    log = plant_log(A0, C0, W0)
    ident = TorqueGainIdentifier(IDENTIFIED)
    ident.pause(log[0][0])  # a push detected at the start of the log
    fitted = [stamp for stamp, state, tau in log if ident.update(stamp, state, tau)]
    guard = ident.config.push_guard
    span = ident.config.window + ident.config.settle
    # The first window ends a full window-plus-settle after the guard: none spans the push.
    assert fitted and fitted[0] >= log[0][0] + guard + span - 1e-9


def test_a_best_effort_and_the_fall_that_follows_are_never_fitted():
    com = adaptive_commander(cold_samples=0)  # no cold-start wait: the best effort at once
    event = DisturbanceEvent(stamp=0.0, state=None, initial=LipfmState(0.0, 0.6, 0.0, 0.0),
                             s0=0.6, case=2, kind='STB', sign=1, recoverable=False,
                             margin=-0.3, trigger='test', classification=None)
    cmd = com.tick(0.0, estimate(0.0, x_dot=0.6), event)
    assert cmd.mode is Mode.UNRECOVERABLE
    for k in range(1, 300):  # the saturated bang while the robot falls: never fitted
        t = k * DT
        cmd = com.tick(t, estimate(t, x=0.6 * t, x_dot=0.6 + 3.0 * t, theta=-2.0 * t * t,
                                   theta_dot=-4.0 * t), None)
        if cmd.mode is not Mode.UNRECOVERABLE:
            break
    assert com.identifier.samples == 0 and com.model_trusted


@pytest.mark.parametrize('draw', [9, 27])
def test_a_robot_far_off_its_model_gets_no_primitive_on_thin_evidence(draw):
    # Two fault draws (all faults, mass and CoM height up to 20 % off) that fell
    # at a quarter of the fault-free limit with the evidence rule alone: the
    # push comes at the cold start, when only 1-3 windows are in.
    from dataclasses import replace
    from hip_reflex.eval.evaluation import controller_config, Push, run_episode
    from hip_reflex.eval.faults import FaultConfig
    from hip_reflex.eval.faulty_plant import FaultyPlant

    def play(config):
        with FaultyPlant(FaultConfig(), np.random.default_rng(8000 + draw)) as plant:
            return run_episode(config, Push(dx_dot=0.069), duration=4.0, seed=None,
                               plant=plant, record=False, stop_on_recovery=0.5)

    config = controller_config('closed_loop')
    assert not play(config).fallen
    evidence_only = replace(config, adaptation=replace(config.adaptation,
                                                       early_tolerance=1e3))
    assert play(evidence_only).fallen
