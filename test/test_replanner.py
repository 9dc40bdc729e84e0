"""Tests of replanner: closed-loop followers on the exact LIPFM, config, orbit tail."""

import math

from hip_reflex.control.control_defaults import IDENTIFIED, tuned_gain
from hip_reflex.control.replanner import (ClosedLoopConfig, orbit_deviation, orbit_reference,
                                          ReplanningFollower, TrackingFollower)
from hip_reflex.model.lipfm import _advance, LipfmParams
from hip_reflex.planning.primitives import mean_torque
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

PARAMS = IDENTIFIED
PLAN = LipfmParams(PARAMS.mass, PARAMS.com_height, PARAMS.inertia, 0.85 * PARAMS.tau_max)
GAIN = tuned_gain()
DT = 0.001
EXACT = ClosedLoopConfig(switch_advance=0.0, handover_time=0.0)  # exact model: no delay


def run_exact(follower, state, seconds=3.0):
    """Tick a follower on the exact LIPFM (closed form per tick); return the log."""
    follower.start(0.0, state)
    log = []
    for k in range(int(round(seconds / DT))):
        now = k * DT
        tau = follower.torque(now, state, DT)
        log.append((now, state, tau, follower.primitive, follower.start_stamp))
        if tau is None:
            break
        state = _advance(state, PARAMS, tau, DT)
    return log


@pytest.mark.parametrize('name, kwargs, match', [
    ('hysteresis', {'reenter_s': 0.01}, 'reenter_s'),
    ('stages', {'max_stages': 0}, 'max_stages'),
    ('negative', {'switch_advance': -0.001}, 'switch_advance'),
    ('period', {'replan_period': 0.0}, 'replan_period'),
    ('weights', {'tracking_q': (1.0, 2.0)}, 'tracking_q'),
    ('flag', {'orbit_tail': 1}, 'orbit_tail'),
])
def test_config_rejects_bad_values_by_name(name, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ClosedLoopConfig(**kwargs)


@settings(max_examples=50, deadline=None)
@given(x=st.floats(-0.1, 0.1), x_dot=st.floats(-0.5, 0.5), elapsed=st.floats(0.0, 2.0))
def test_orbit_reference_is_on_the_stable_orbit_and_decays(x, x_dot, elapsed):
    w = PARAMS.omega
    ref = orbit_reference((x, x_dot, 0.3, 0.1), w, elapsed)
    assert w * ref[0] + ref[1] == pytest.approx(0.0, abs=1e-12)
    assert ref[0] == pytest.approx((w * x - x_dot) / (2 * w) * math.exp(-w * elapsed), abs=1e-15)
    dev = orbit_deviation((x, x_dot, 0.3, 0.1), w)
    # Only the S part is left: D of the deviation is zero, S unchanged.
    assert w * dev[0] - dev[1] == pytest.approx(0.0, abs=1e-12)
    assert w * dev[0] + dev[1] == pytest.approx(w * x + x_dot, abs=1e-12)
    assert dev[2:] == (0.3, 0.1)


def test_tracking_on_the_exact_model_plays_the_nominal_and_lands():
    state = (0.005, 0.2, 0.0, 0.0)
    follower = TrackingFollower(PARAMS, PLAN, GAIN, EXACT, theta_max=1.25)
    log = run_exact(follower, state)
    prim = log[0][3]
    assert prim.tau_max == pytest.approx(PLAN.tau_max)
    for now, _, tau, _, _ in log[:-1]:
        # No deviation from the nominal: the command is the feed-forward alone (up
        # to the O(dt^2) difference of a tick-mean torque at a switch, ~1e-4 N m).
        assert tau == pytest.approx(mean_torque(prim, now, now + DT), abs=1e-3)
    end = log[-1][1]
    assert log[-1][2] is None and follower.stages == 1
    assert abs(PARAMS.omega * end[0] + end[1]) < EXACT.handover_s
    assert abs(end[2]) < EXACT.handover_theta and abs(end[3]) < EXACT.handover_theta_dot


@pytest.mark.parametrize('state', [(0.005, 0.2, 0.0, 0.0), (0.0, 0.0, 0.75, 0.0),
                                   (0.005, 0.2, 0.0, 0.5)])
def test_replanning_on_the_exact_model_keeps_one_plan(state):
    # Re-solving from the exact state (the remainders at a ~ 0, past aT and bT)
    # reproduces the running plan: the end time stays put, no chattering.
    follower = ReplanningFollower(PARAMS, PLAN, GAIN, EXACT, theta_max=1.25)
    log = run_exact(follower, state)
    first = log[0][3]
    ends = [start + prim.T for _, _, tau, prim, start in log if tau is not None]
    assert follower.replans > 50
    assert max(ends) - min(ends) < 2e-3
    signs = {math.copysign(1.0, tau) for _, _, tau, _, _ in log if tau}
    assert signs == {1.0, -1.0}
    end = log[-1][1]
    assert abs(PARAMS.omega * end[0] + end[1]) < 0.02 and abs(end[2]) < 0.02
    assert first.T > 0.5


def test_pitch_guard_brakes_fully_near_the_limit():
    follower = TrackingFollower(PARAMS, PLAN, GAIN, ClosedLoopConfig(pitch_guard=1.25))
    follower.start(0.0, (0.0, 0.0, 1.0, 0.5))
    # 1.2 rad moving on at 1.5 rad/s: stops beyond 1.25 even with full braking.
    tau = follower._pitch_guard((0.0, 0.0, 1.2, 1.5), 5.0)
    assert tau == -PARAMS.tau_max and 'pitch guard' in follower.reason
    assert follower._pitch_guard((0.0, 0.0, 0.2, 0.5), 5.0) == 5.0
    assert follower._pitch_guard((0.0, 0.0, 1.2, -1.5), 5.0) == 5.0  # already returning


def test_pitch_guard_latches_until_the_trunk_stops_then_retracks_once():
    follower = TrackingFollower(PARAMS, PLAN, GAIN, ClosedLoopConfig(pitch_guard=1.25))
    follower.start(0.0, (0.0, 0.05, 1.0, 0.5))
    # 1.2 rad moving on at 1.5 rad/s: the guard brakes fully ...
    state = (0.0, 0.05, 1.2, 1.5)
    assert follower.torque(0.01, state, DT) == -PARAMS.tau_max
    replans = follower.replans
    # ... and keeps braking, without a new nominal, while the trunk still moves away,
    # even where a fresh plan would not brake (no switching between plan and brake).
    for k, (theta, rate) in enumerate([(1.21, 1.2), (1.22, 0.6), (1.225, 0.05)]):
        assert follower.torque(0.011 + k * DT, (0.0, 0.05, theta, rate), DT) == -PARAMS.tau_max
        assert 'braking until the trunk stops' in follower.reason
    assert follower.replans == replans
    # The trunk turned: one fresh nominal from here, its torque (no longer the latch).
    follower.torque(0.02, (0.0, 0.05, 1.225, -0.05), DT)
    assert follower.replans == replans + 1
    assert 'braking until' not in follower.reason


def test_tuned_gain_equals_the_lqr_module_for_diagonal_weights():
    from hip_reflex.control.control_defaults import lqr_gain, TUNED_Q, TUNED_R
    from hip_reflex.control.lqr import design_lqr
    import numpy as np
    expected = np.asarray(design_lqr(PARAMS, TUNED_Q, TUNED_R)).ravel()
    assert np.allclose(lqr_gain(PARAMS, TUNED_Q, TUNED_R), expected, rtol=1e-9)
    # A fifth entry (a weight on S = omega x + x_dot) changes the gain.
    with_s = lqr_gain(PARAMS, TUNED_Q + (100.0,), TUNED_R)
    assert with_s != pytest.approx(tuple(expected))
    with pytest.raises(ValueError, match='q must be 4 or 5'):
        lqr_gain(PARAMS, (1.0, 2.0, 3.0), 1.0)
    with pytest.raises(ValueError, match='r must be finite and > 0'):
        lqr_gain(PARAMS, TUNED_Q, 0.0)
