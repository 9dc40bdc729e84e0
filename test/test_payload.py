"""
The standing law's payload estimate (hip_reflex.control.payload) and the Commander's use of it.

Closed-form checks: a robot at rest whose estimate is biased and whose trunk
needs a holding torque is corrected to its true CoM and held with that
torque; the estimate is bounded (anti-windup) and learns only while
STANDING; the Commander keeps it through a primitive.  On the simulated
robot (no ROS) a fore/aft payload offset leans the plain LQR by about
0.75 rad at rest, and the estimate brings it upright.
"""

import math

from hip_reflex.control.commander import Commander, CommanderConfig, Mode
from hip_reflex.control.control_defaults import IDENTIFIED, tuned_gain
from hip_reflex.control.lqr import integral_eigenvalues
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
Q_HIP, Q_KNEE = standing_pose(MODEL)
DT = 0.001
ON = PayloadConfig(enabled=True)


def est(t, x=0.0, x_dot=0.0, theta=0.0, theta_dot=0.0):
    return EstimatedState(stamp=t, x=x, x_dot=x_dot, theta=theta, theta_dot=theta_dot,
                          z=MODEL.com_height, z_dot=0.0, q_hip=Q_HIP, q_knee=Q_KNEE,
                          joint_stamp=t, imu_stamp=t)


@pytest.mark.parametrize('field, value', [('window_time', 0.0), ('blend_time', -1.0),
                                          ('offset_limit', math.nan), ('trim_rate', 0.0),
                                          ('enabled', 1), ('rate_gate', True)])
def test_config_refuses_bad_values_naming_them(field, value):
    with pytest.raises(InvalidParameter, match=field):
        PayloadConfig(**{field: value})
    with pytest.raises(InvalidParameter, match='PayloadConfig'):
        PayloadEstimate('on')


def test_at_rest_the_corrected_cm_is_the_true_one_and_the_hold_is_fed_forward():
    """At rest (true CoM over the feet) ``x`` reads 3 mm and 2 N m hold the trunk upright."""
    estimate = PayloadEstimate(ON)
    bias, hold = 0.003, -2.0
    for k in range(3000):
        estimate.update(DT, est(k * DT, x=bias), hold, False, PARAMS)
    assert estimate.windows >= 5
    corrected = estimate.corrected(est(3.0, x=bias))
    assert corrected.x == pytest.approx(0.0, abs=2e-5)
    assert estimate.feedforward(0.0, PARAMS) == pytest.approx(hold, rel=1e-2)
    assert estimate.p_x == pytest.approx(-hold / (PARAMS.mass * PARAMS.gravity), rel=1e-2)
    assert estimate.p_z == pytest.approx(0.0, abs=1e-6)  # upright windows do not tell p_z


def test_the_estimate_is_bounded_and_learns_only_at_rest_unsaturated():
    cfg = PayloadConfig(enabled=True, offset_limit=0.01, trim_limit=0.002)
    estimate = PayloadEstimate(cfg)
    for k in range(5000):  # a huge bias, a lean and a torque beyond any payload
        estimate.update(DT, est(k * DT, x=0.5, theta=0.04), 18.0, False, PARAMS)
    assert abs(estimate.coarse) <= 0.01 + 1e-12 and abs(estimate.trim) <= 0.002 + 1e-12
    assert abs(estimate.p_x) <= 0.01 + 1e-12 and abs(estimate.p_z) <= 0.01 + 1e-12
    assert estimate.trim == pytest.approx(0.002)  # the trim integrated the pitch to its bound
    for state, saturated in ((est(0.0, x=0.01, theta_dot=0.5), False),
                             (est(0.0, x=0.01, x_dot=0.2), False), (est(0.0, x=0.01), True)):
        idle = PayloadEstimate(ON)
        for k in range(2000):
            idle.update(DT, state, -3.0, saturated, PARAMS)
        assert idle.windows == 0 and idle.offset == 0.0 and idle.p_x == 0.0
    off = PayloadEstimate(PayloadConfig())
    for k in range(2000):
        off.update(DT, est(k * DT, x=0.01), -3.0, False, PARAMS)
    assert off.windows == 0 and off.corrected(est(0.0, x=0.01)).x == 0.01


def test_the_commander_learns_standing_and_keeps_it_through_a_primitive():
    gain = tuned_gain(PARAMS)
    config = CommanderConfig(lqr_gain=gain, control_period=DT, controller='open_loop',
                             payload=ON)
    com = Commander(MODEL, config)
    k = 0
    for k in range(2000):  # at rest with a biased estimate
        cmd = com.tick(k * DT, est(k * DT, x=0.004))
        assert cmd.mode is Mode.STANDING
    learnt = com.payload  # (the state does not answer the torque: it reads as a hold)
    assert learnt[0] + learnt[1] == pytest.approx(-0.004, abs=5e-4)  # x + b0 + d(0) = 0
    detector = PushDetector(PARAMS)
    primitive_ticks = 0
    for j in range(1, 400):  # pushed; then (while the primitive plays) a rest state
        t = (k + j) * DT
        pushed = est(t, x=0.004, x_dot=0.15) if j < 5 else est(t, x=0.02)
        event = detector.update(pushed)
        cmd = com.tick(t, pushed, event)
        if cmd.mode is Mode.PRIMITIVE:
            primitive_ticks += 1
            assert com.payload == learnt
    assert primitive_ticks > 100
    com.reset()
    assert com.payload == learnt  # what it learnt is of the robot


def test_tuned_pitch_integral_poles_are_the_documented_ones():
    """Integral action alone with the tuned K: the slowest poles at -0.97 +- 0.57j 1/s."""
    gain = tuned_gain(IDENTIFIED)
    eig = integral_eigenvalues(IDENTIFIED, gain, 0.01 * gain[0])
    slow = sorted(eig, key=lambda e: e.real)[-1]
    assert slow.real == pytest.approx(-0.97, abs=0.01)
    assert abs(slow.imag) == pytest.approx(0.57, abs=0.01)
    assert (integral_eigenvalues(IDENTIFIED, gain, 0.06 * gain[0]).real > 0.0).any()


@pytest.mark.sim
def test_a_fore_aft_payload_stands_upright_with_the_estimate_and_leans_without():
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
            tail = (r.time > 5.5) & (r.time <= 6.0)
            lean[enabled] = float(np.max(np.abs(r.truth[tail, 2])))
            assert np.max(np.abs(r.truth[tail, 0])) < 0.01  # the CoM over the feet
    assert lean[False] > 0.5
    assert lean[True] < 0.03


def test_the_parameter_reaches_the_generator_and_the_standalone_lqr_node():
    """``payload.enabled`` is shared: both Commanders' configurations carry it."""
    from hip_reflex.nodes.generator_config import generator_config_from, GENERATOR_SPECS
    from hip_reflex.nodes.lqr_node import lqr_config_from, LQR_SPECS
    for enabled in (False, True):
        values = {spec.name: spec.default for spec in GENERATOR_SPECS}
        values.update({'payload.enabled': enabled, 'payload.window_time': 0.7})
        commander = generator_config_from(values).commander
        assert commander.payload == PayloadConfig(enabled=enabled, window_time=0.7)
        values = {spec.name: spec.default for spec in LQR_SPECS}
        values.update({'payload.enabled': enabled, 'payload.window_time': 0.7})
        assert lqr_config_from(values).shared.payload == commander.payload
