"""Tests of detector: once per push, hysteresis, hold times, re-arming, new pushes."""

import math

from hip_reflex.estimation.detector import DetectorConfig, PushDetector
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.lipfm import advance_constant_torque, LipfmState
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.table1 import classify_disturbance
from hip_reflex.planning.solver import solve_primitive
import pytest

MODEL = RobotModel()
PARAMS = MODEL.lipfm_params()
OMEGA = PARAMS.omega
DT = 0.001


def est(t, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0):
    return EstimatedState(stamp=t, x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot,
                          z=0.4, z_dot=0.0, joint_stamp=t, imu_stamp=t)


def from_lipfm(t, s):
    return est(t, s.x, s.x_dot, s.theta, s.theta_dot)


def feed(det, states):
    return [e for e in (det.update(s) for s in states) if e is not None]


def test_quiet_standing_gives_no_event():
    det = PushDetector(PARAMS)
    states = [est(k * DT, x=1e-4 * math.sin(k), x_dot=1e-3 * math.cos(k),
                  theta=1e-3 * math.sin(0.3 * k), theta_dot=0.01 * math.cos(k))
              for k in range(2000)]
    assert feed(det, states) == []
    assert det.armed and det.event_count == 0


def test_stb_push_detected_once_with_table1_case():
    det = PushDetector(PARAMS)
    assert feed(det, [est(k * DT) for k in range(10)]) == []
    pushed = LipfmState(0.005, 0.2, 0.0, 0.0)
    event = det.update(from_lipfm(10 * DT, pushed))
    assert event is not None and event.trigger == 'threshold'
    reference = classify_disturbance(pushed, PARAMS)
    assert event.case == reference.case == 2  # forward push through the CoM
    assert event.kind == 'STB' and event.sign == 1
    assert event.recoverable
    assert event.s0 == pytest.approx(OMEGA * 0.005 + 0.2)
    assert event.margin == pytest.approx(1.0 - event.s0 / PARAMS.phi)
    assert event.initial == pushed
    assert event.stamp == pytest.approx(10 * DT)
    # Still disturbed for a long time (a smooth, slowly decaying state): no second event.
    later = [est((11 + k) * DT, x=0.005, x_dot=0.2 * math.exp(-k * DT)) for k in range(3000)]
    assert feed(det, later) == []
    assert not det.armed and det.event_count == 1


@pytest.mark.parametrize('theta, theta_dot, kind', [(0.75, 0.0, 'ATB'), (0.0, 0.5, 'ATB')])
def test_posture_disturbance_detected(theta, theta_dot, kind):
    det = PushDetector(PARAMS)
    event = det.update(est(0.0, theta=theta, theta_dot=theta_dot))
    assert event is not None and event.kind == kind
    assert event.case == classify_disturbance(LipfmState(0.0, 0.0, theta, theta_dot),
                                              PARAMS).case


def test_noisy_push_through_com_is_stb():
    det = PushDetector(PARAMS)
    pushed = LipfmState(0.005, 0.2, 0.002, -0.01)  # posture at the noise level
    event = det.update(from_lipfm(0.0, pushed))
    assert (event.case, event.kind) == (2, 'STB')
    strict = PushDetector(PARAMS, DetectorConfig(classify_theta_tol=0.001))
    assert strict.update(from_lipfm(0.0, pushed)).kind == 'UTB'


def test_utb_push_case():
    det = PushDetector(PARAMS)
    pushed = LipfmState(0.005, 0.2, 0.0, 0.5)
    event = det.update(from_lipfm(0.0, pushed))
    assert event.kind == 'UTB'
    assert event.case == classify_disturbance(pushed, PARAMS).case
    assert event.sign == classify_disturbance(pushed, PARAMS).sign


def test_between_thresholds_neither_triggers_nor_rearms():
    cfg = DetectorConfig()
    det = PushDetector(PARAMS, cfg)
    mid = 0.5 * (cfg.s_trigger + cfg.s_clear)  # [m/s]
    assert feed(det, [est(k * DT, x_dot=mid) for k in range(500)]) == []
    assert det.update(est(0.5, x_dot=2 * cfg.s_trigger)) is not None
    # Back between the thresholds for much longer than clear_hold: stays disarmed.
    assert feed(det, [est(0.5 + k * DT, x_dot=mid) for k in range(1, 1000)]) == []
    assert not det.armed


def test_rearms_after_clear_hold_and_detects_next_push():
    cfg = DetectorConfig(clear_hold=0.1)
    det = PushDetector(PARAMS, cfg)
    assert det.update(est(0.0, x_dot=0.2)) is not None
    # Quiet for less than clear_hold, interrupted: not re-armed.
    assert feed(det, [est(0.001 + k * DT) for k in range(50)]) == []
    assert det.update(est(0.052, x_dot=0.015)) is None  # above s_clear: timer restarts
    assert feed(det, [est(0.053 + k * DT) for k in range(99)]) == []
    assert not det.armed
    assert feed(det, [est(0.152 + k * DT) for k in range(2)]) == []
    assert det.armed
    second = det.update(est(0.2, x_dot=-0.2))
    assert second is not None and second.sign == -1 and det.event_count == 2


def test_rearm_needs_theta_too():
    det = PushDetector(PARAMS, DetectorConfig(clear_hold=0.05))
    assert det.update(est(0.0, theta=0.2)) is not None
    assert feed(det, [est(0.001 + k * DT, theta=0.02) for k in range(200)]) == []
    assert not det.armed


def test_trigger_hold_filters_short_blips():
    det = PushDetector(PARAMS, DetectorConfig(trigger_hold=0.005))
    blip = [est(k * DT, x_dot=0.1) for k in range(4)] + [est(0.004)]
    assert feed(det, blip) == []
    sustained = [est(0.01 + k * DT, x_dot=0.1) for k in range(7)]
    events = feed(det, sustained)
    assert len(events) == 1 and events[0].stamp == pytest.approx(0.015)


def primitive_run(push_at=None, impulse=0.2, steps=None, spread=1):
    """
    Exact LIPFM under a planned primitive sampled at 1 kHz, optionally pushed mid-way.

    The push adds ``impulse`` to x_dot, spread evenly over ``spread`` ticks.
    """
    det = PushDetector(PARAMS)
    state = LipfmState(0.005, 0.2, 0.0, 0.0)
    first = det.update(from_lipfm(0.0, state))
    prim = solve_primitive(state, PARAMS)
    events = []
    steps = steps or int(prim.T / DT)
    for k in range(steps):
        tau = float(prim.torque(k * DT))
        state = advance_constant_torque(state, PARAMS, tau, DT)
        if push_at is not None and push_at <= k + 1 < push_at + spread:
            state = LipfmState(state.x, state.x_dot + impulse / spread, state.theta,
                               state.theta_dot)
        event = det.update(from_lipfm((k + 1) * DT, state))
        if event is not None:
            events.append((k + 1, event))
    return first, events


def test_primitive_itself_never_looks_like_a_push():
    first, events = primitive_run()
    assert first is not None
    assert events == []


@pytest.mark.parametrize('impulse', [0.15, -0.15])
def test_new_push_during_primitive_is_detected_once(impulse):
    _, events = primitive_run(push_at=300, impulse=impulse)
    assert len(events) == 1
    k, event = events[0]
    assert k == 300 and event.trigger == 'jump'
    assert event.stamp == pytest.approx(0.3)


def test_push_spread_over_ticks_during_primitive_is_detected_once():
    _, events = primitive_run(push_at=300, impulse=0.2, spread=20)
    assert len(events) == 1
    k, event = events[0]
    assert 300 < k < 300 + 25 and event.trigger == 'jump'


def test_older_states_ignored_and_non_finite_rejected():
    det = PushDetector(PARAMS)
    det.update(est(1.0))
    assert det.update(est(0.5, x_dot=1.0)) is None
    assert det.armed
    with pytest.raises(ValueError, match='non-finite'):
        det.update(est(2.0, x=math.nan))


def test_reset_rearms():
    det = PushDetector(PARAMS)
    assert det.update(est(0.0, x_dot=0.2)) is not None
    det.reset()
    assert det.armed and det.event_count == 0
    assert det.update(est(0.0, x_dot=0.2)) is not None


def test_custom_classifier_is_used():
    class Fake:
        case, kind, sign, recoverable, margin = 5, 'UTB', 1, False, -0.5
    det = PushDetector(PARAMS, classifier=lambda state, params, **tolerances: Fake())
    event = det.update(est(0.0, x_dot=0.2))
    assert (event.case, event.recoverable, event.margin) == (5, False, -0.5)


@pytest.mark.parametrize('kwargs, name', [
    ({'s_clear': 0.05}, 's_clear'),
    ({'theta_dot_clear': 0.3}, 'theta_dot_clear'),
    ({'s_trigger': -1.0}, 's_trigger'),
    ({'clear_hold': math.nan}, 'clear_hold'),
    ({'jump_window': 0.0}, 'jump_window'),
    ({'s_jump': math.inf}, 's_jump'),
])
def test_config_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DetectorConfig(**kwargs)


def test_theta_trigger_can_be_disabled():
    det = PushDetector(PARAMS, DetectorConfig(theta_trigger=math.inf))
    assert det.update(est(0.0, theta=0.75)) is None
