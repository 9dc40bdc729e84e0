"""Tests of remainder: the one- and two-segment remainders of a running primitive."""

import math

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import LipfmParams, propagate
from hip_reflex.planning.limits import pitch_peak
from hip_reflex.planning.remainder import (solve_final_two_level, solve_one_segment,
                                           solve_two_segments)
from hip_reflex.planning.solver import solve_primitive
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

PARAMS = IDENTIFIED
W = PARAMS.omega


def end_state(state, params, profile):
    """Exact LIPFM state at the end of ``profile`` (closed form, lipfm.propagate)."""
    return propagate(state, params, profile, profile.T)


@settings(max_examples=40, deadline=None)
@given(s0=st.floats(-0.6, 0.6), theta_dot0=st.floats(-1.0, 1.0), fraction=st.floats(0.05, 0.95))
def test_two_segment_remainder_of_a_primitive_is_its_own_rest(s0, theta_dot0, fraction):
    # Past aT the rest of an exact primitive is a two-segment remainder at the same level.
    start = (0.0, s0 * PARAMS.phi, 0.0, theta_dot0)
    prim = solve_primitive(start, PARAMS, 'UTB')
    t_a, t_b, t_end = prim.switch_times()
    if t_b - t_a < 1e-3:
        return
    t = t_a + fraction * (t_b - t_a)
    now = propagate(start, PARAMS, prim, t).as_tuple()
    rem = solve_two_segments(now, PARAMS, prim.sign, PARAMS.tau_max, PARAMS.tau_max,
                             u_min_fraction=0.5)
    assert rem.a == 0.0 and rem.sign == prim.sign
    assert rem.tau_max == pytest.approx(PARAMS.tau_max, rel=1e-6)
    assert rem.T == pytest.approx(t_end - t, rel=1e-6, abs=1e-9)
    assert rem.b * rem.T == pytest.approx(t_b - t, rel=1e-5, abs=1e-8)


def test_two_segment_remainder_meets_all_three_end_conditions_at_a_free_level():
    start = (0.005, 0.2, 0.0, 0.0)
    prim = solve_primitive(start, PARAMS, 'UTB')
    t = 0.5 * (prim.switch_times()[0] + prim.switch_times()[1])
    now = list(propagate(start, PARAMS, prim, t).as_tuple())
    now[1] += 0.01  # off the plan: the level must change
    rem = solve_two_segments(tuple(now), PARAMS, prim.sign, 0.85 * PARAMS.tau_max,
                             PARAMS.tau_max)
    end = end_state(tuple(now), PARAMS, rem)
    assert abs(W * end.x + end.x_dot) < 1e-7
    assert abs(end.theta) < 1e-9 and abs(end.theta_dot) < 1e-9
    assert rem.tau_max != pytest.approx(PARAMS.tau_max, rel=1e-3)


def test_two_segment_pitch_bound_keeps_the_peak_within_the_limit():
    # Trunk moving away from upright: the limit is a lower bound on the level.
    now = (0.0, -0.1, 0.9, 2.0)
    u_pitch = PARAMS.inertia * 2.0 ** 2 / (2.0 * (1.1 - 0.9))
    rem = solve_two_segments(now, PARAMS, 1, 10.0, PARAMS.tau_max, theta_max=1.1)
    assert rem.tau_max >= u_pitch - 1e-9
    assert pitch_peak(now, PARAMS, rem) <= 1.1 + 1e-9


def test_one_segment_remainder_ends_upright():
    start = (0.005, 0.2, 0.0, 0.0)
    prim = solve_primitive(start, PARAMS, 'UTB')
    t_b, t_end = prim.switch_times()[1:]
    t = 0.5 * (t_b + t_end)
    now = propagate(start, PARAMS, prim, t).as_tuple()
    rem = solve_one_segment(now, PARAMS, prim.sign, PARAMS.tau_max, s_tolerance=1e-6)
    assert rem.a == rem.b == 0.0
    assert rem.tau_max == pytest.approx(PARAMS.tau_max, rel=1e-9)
    assert rem.T == pytest.approx(t_end - t, rel=1e-9)
    end = end_state(now, PARAMS, rem)
    assert abs(end.theta) < 1e-12 and abs(end.theta_dot) < 1e-12


def test_one_segment_remainder_errors_name_the_reason():
    with pytest.raises(UnrecoverableDisturbance, match='cannot bring') as info:
        solve_one_segment((0.0, 0.0, 0.1, 0.5), PARAMS, 1, PARAMS.tau_max, s_tolerance=1.0)
    assert info.value.reason == 'duration_limit'
    with pytest.raises(UnrecoverableDisturbance, match='needs u'):
        solve_one_segment((0.0, 0.0, 0.001, -5.0), PARAMS, 1, PARAMS.tau_max, s_tolerance=1.0)
    with pytest.raises(UnrecoverableDisturbance, match='ends at S'):
        solve_one_segment((0.0, 0.3, 0.2, -2.0), PARAMS, 1, PARAMS.tau_max, s_tolerance=1e-3)


def test_final_two_level_meets_s_that_one_segment_cannot():
    start = (0.005, 0.2, 0.0, 0.0)
    prim = solve_primitive(start, LipfmParams(PARAMS.mass, PARAMS.com_height, PARAMS.inertia,
                                              0.85 * PARAMS.tau_max), 'UTB')
    t_b, t_end = prim.switch_times()[1:]
    now = list(propagate(start, PARAMS, prim, t_b + 0.2 * (t_end - t_b)).as_tuple())
    now[1] += 0.003
    with pytest.raises(UnrecoverableDisturbance):
        solve_one_segment(tuple(now), PARAMS, prim.sign, PARAMS.tau_max, s_tolerance=1e-3)
    prof = solve_final_two_level(tuple(now), PARAMS, prim.sign, 0.8 * (t_end - t_b),
                                 PARAMS.tau_max)
    end = end_state(tuple(now), PARAMS, prof)
    assert abs(W * end.x + end.x_dot) < 1e-8
    assert abs(end.theta) < 1e-9 and abs(end.theta_dot) < 1e-9
    levels = [tau for _, tau in prof.segments()]
    assert all(0.0 <= prim.sign * tau <= PARAMS.tau_max for tau in levels)
    assert prof.torque(0.0) == levels[0] and prof.torque(prof.T) == 0.0
    assert prof.torque(0.75 * prof.T) == levels[1]


def test_final_two_level_without_a_root_raises():
    with pytest.raises(UnrecoverableDisturbance, match='two-level'):
        solve_final_two_level((0.0, 0.4, 0.01, -0.01), PARAMS, 1, 0.1, PARAMS.tau_max)
    with pytest.raises(UnrecoverableDisturbance, match='positive duration'):
        solve_final_two_level((0.0, 0.0, 0.1, -1.0), PARAMS, 1, 0.0, PARAMS.tau_max)
    assert math.isfinite(PARAMS.phi)
