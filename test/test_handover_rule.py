"""Tests of the hand-over rule: a push the LQR settles sooner than the primitive is the LQR's."""

import math

from hip_reflex.control.commander import Commander, CommanderConfig, Mode
from hip_reflex.control.control_defaults import IDENTIFIED, tuned_gain
from hip_reflex.control.lqr import lipfm_matrices
from hip_reflex.control.lqr_settling import lqr_settling_time
from hip_reflex.control.replanner import ClosedLoopConfig, ReplanningFollower, TrackingFollower
from hip_reflex.errors import InvalidParameter
from hip_reflex.estimation.detector import PushDetector
from hip_reflex.estimation.estimator import EstimatedState
from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.lipfm import advance_constant_torque, LipfmParams, LipfmState
from hip_reflex.model.robot_model import RobotModel
import numpy as np
import pytest
from scipy.linalg import expm

PARAMS = IDENTIFIED
GAIN = tuned_gain()
BOX = (0.02, 0.02, 0.1)


def budget(kappa):
    """Return the plan's LIPFM with ``kappa tau_max``."""
    return LipfmParams(PARAMS.mass, PARAMS.com_height, PARAMS.inertia, kappa * PARAMS.tau_max)


def test_settling_time_matches_the_linear_closed_loop_where_the_lqr_is_unsaturated():
    # A small push: |K s| < tau_max all along, so the zero-order-hold closed
    # loop (Ad - Bd K)^k s0 is the prediction; its box time computed here.
    step = 0.005
    state = (0.0, 0.03, 0.0, 0.0)
    a, b = lipfm_matrices(PARAMS)
    m = expm(np.block([[a, b], [np.zeros((1, 5))]]) * step)
    ad, bd = m[:4, :4], m[:4, 4:]
    closed = ad - bd @ np.asarray(GAIN).reshape(1, 4)
    s = np.array(state)
    inside = []
    for _ in range(801):
        assert abs(np.dot(GAIN, s)) < PARAMS.tau_max
        inside.append(abs(PARAMS.omega * s[0] + s[1]) < BOX[0] and abs(s[2]) < BOX[1]
                      and abs(s[3]) < BOX[2])
        s = closed @ s
    last_out = max(k for k, ok in enumerate(inside) if not ok)
    expected = (last_out + 1) * step
    assert lqr_settling_time(state, PARAMS, GAIN, BOX, step=step) == pytest.approx(expected)
    assert 0.3 < expected < 2.0


def test_settling_time_is_zero_in_the_box_inf_past_the_deadline_and_grows_with_the_push():
    assert lqr_settling_time((0.0, 0.005, 0.0, 0.0), PARAMS, GAIN, BOX) == 0.0
    small = lqr_settling_time((0.0, 0.1, 0.0, 0.0), PARAMS, GAIN, BOX)
    large = lqr_settling_time((0.0, 0.2, 0.0, 0.0), PARAMS, GAIN, BOX)
    assert math.isfinite(small) and large > small
    assert lqr_settling_time((0.0, 0.2, 0.0, 0.0), PARAMS, GAIN, BOX,
                             deadline=0.5 * large) == math.inf
    assert lqr_settling_time((0.0, 0.2, 0.0, 0.0), PARAMS, GAIN, BOX,
                             deadline=large + 0.01) == large
    # Beyond capture with the LQR's torque: never.
    assert lqr_settling_time((0.0, 0.9 * PARAMS.phi + 0.5, 0.0, 0.0), PARAMS, GAIN,
                             BOX) == math.inf


@pytest.mark.parametrize('kwargs, name', [
    ({'box': (0.02, 0.0, 0.1)}, 'box'), ({'box': (0.02, 0.02)}, 'box'),
    ({'step': 0.0}, 'step'), ({'horizon': 0.001}, 'horizon'), ({'deadline': -1.0}, 'deadline'),
])
def test_settling_time_rejects_bad_input_by_name(kwargs, name):
    args = {'box': BOX, **kwargs}
    box = args.pop('box')
    with pytest.raises(InvalidParameter, match=name):
        lqr_settling_time((0.0, 0.1, 0.0, 0.0), PARAMS, GAIN, box, **args)


@pytest.mark.parametrize('cls', [TrackingFollower, ReplanningFollower])
def test_a_push_the_lqr_settles_sooner_is_handed_over_at_once(cls):
    # With 5 % of tau_max for the plan a small trunk push takes a long primitive.
    follower = cls(PARAMS, budget(0.05), GAIN, ClosedLoopConfig(), theta_max=1.25, mu=0.8)
    state = (0.0, 0.0, 0.0, 0.3)
    follower.start(0.0, state)
    assert follower.lqr_faster and follower.lqr_time <= follower.primitive.T
    assert follower.torque(0.0, state, 0.001) is None
    assert 'LQR settles sooner' in follower.reason
    # The rule off: the primitive is followed.
    off = cls(PARAMS, budget(0.05), GAIN, ClosedLoopConfig(lqr_handover=False),
              theta_max=1.25, mu=0.8)
    off.start(0.0, state)
    assert not off.lqr_faster and off.torque(0.0, state, 0.001) is not None


@pytest.mark.parametrize('cls', [TrackingFollower, ReplanningFollower])
@pytest.mark.parametrize('state', [(0.0, 0.2, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0),
                                   (0.0, 0.2, 0.0, 0.5)])
def test_the_deployed_budget_follows_the_paper_pushes(cls, state):
    follower = cls(PARAMS, budget(0.85), GAIN, ClosedLoopConfig(), theta_max=1.25, mu=0.8)
    follower.start(0.0, state)
    assert not follower.lqr_faster and follower.primitive.T < follower.lqr_time
    assert follower.torque(0.0, state, 0.001) is not None


def _episode(controller, headroom, push, steps=2500):
    """Run the exact LIPFM through the detector and the Commander (ZOH per tick)."""
    model = RobotModel()
    params = model.lipfm_params()
    q_hip, q_knee = standing_pose(model)
    config = CommanderConfig(lqr_gain=GAIN, control_period=0.001, controller=controller,
                             torque_headroom=headroom, theta_max=1.25)
    det, com = PushDetector(params), Commander(model, config)
    state, commands = LipfmState(0.0, 0.0, 0.0, 0.0), []
    for k in range(steps):
        t = k * 0.001
        if k == 10:
            state = LipfmState(state.x + push[0], state.x_dot + push[1], state.theta,
                               state.theta_dot + push[2])
        measured = EstimatedState(stamp=t, x=state.x, x_dot=state.x_dot, theta=state.theta,
                                  theta_dot=state.theta_dot, z=model.com_height, z_dot=0.0,
                                  q_hip=q_hip, q_knee=q_knee, joint_stamp=t, imu_stamp=t)
        cmd = com.tick(t, measured, det.update(measured))
        commands.append(cmd)
        state = advance_constant_torque(state, params, cmd.tau, 0.001)
    return commands


def test_the_commander_gives_a_handed_push_to_the_plain_lqr_without_re_entry():
    # 5 % of tau_max for the plan: a small push takes a long primitive.
    push = (0.0, 0.01, 0.3)
    reflex = _episode('closed_loop', 0.05, push)
    lqr = _episode('lqr', 0.05, push)
    assert any('LQR settles sooner' in c.reason for c in reflex)
    assert all(c.mode is Mode.STANDING for c in reflex)  # no primitive, no re-entry
    # The plain LQR (no orbit tail): the same torques as the LQR controller.
    assert [c.tau for c in reflex] == pytest.approx([c.tau for c in lqr], abs=1e-9)


def test_the_box_hands_over_only_where_the_lqr_settles_soon():
    # Inside the box |S| < 0.02, |theta| < 0.02, |theta_dot| < 0.1, but the LQR
    # pulls the CoM back through the trunk: 0.86 s to the recovery test (a
    # measured hand-over state of a trunk push on the SEA plant).
    slow = (0.0096, -0.033, -0.0047, -0.0422)
    assert lqr_settling_time(slow, PARAMS, GAIN, (0.01, 0.01, 0.05), step=0.001) > 0.5
    settled = (0.0, 0.001, 0.001, 0.0)
    for cls in (TrackingFollower,):
        follower = cls(PARAMS, budget(0.85), GAIN, ClosedLoopConfig())
        assert not follower.in_handover_box(slow)
        assert follower.in_handover_box(settled)
        box_only = cls(PARAMS, budget(0.85), GAIN, ClosedLoopConfig(handover_settle=0.0))
        assert box_only.in_handover_box(slow) and box_only.in_handover_box(settled)
        assert not follower.in_handover_box((0.0, 0.05, 0.0, 0.0))  # outside the box
    # The re-planning follower hands over by the box alone.
    assert ReplanningFollower(PARAMS, budget(0.85), GAIN, ClosedLoopConfig()).in_handover_box(slow)


@pytest.mark.parametrize('box', [(0.01, 0.01), (0.01, 0.0, 0.05), (0.01, math.nan, 0.05),
                                 [0.01, 0.01, 0.05]])
def test_the_settle_box_is_checked(box):
    with pytest.raises(ValueError, match='settle_box'):
        ClosedLoopConfig(settle_box=box)
