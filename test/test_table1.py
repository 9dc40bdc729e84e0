"""Tests of the reconstructed Table 1 against the assumption-free universal solver."""

import math

from hip_reflex import (classify_disturbance, InvalidParameter, InvalidState, LipfmParams,
                        posture_lambda, posture_t_min, solve_primitive, solve_universal,
                        switch_fractions)
from hip_reflex.model.posture import offset_gap
from hypothesis import assume, given, settings, strategies as st
import pytest

PAPER = LipfmParams(mass=10.0, com_height=0.4, inertia=0.8, tau_max=20.0, gravity=9.8)
SIGMA, PHI, OMEGA = PAPER.sigma, PAPER.phi, PAPER.omega


def threshold_gap(theta, theta_dot):
    t_min = posture_t_min(theta, theta_dot, SIGMA)
    return offset_gap(OMEGA, t_min, posture_lambda(theta, theta_dot, SIGMA))


def check_against_universal(state, expected_case):
    result = classify_disturbance(state, PAPER)
    assert result.case == expected_case, result
    ref = solve_universal(state, PAPER)
    assert result.sign == ref.sign, (result, ref)
    assert solve_primitive(state, PAPER).sign == ref.sign
    if result.posture_sign != 0:
        # (a, b) at T_min: (0, lambda) for the posture's sign, (lambda, 1) for the other.
        a, b = switch_fractions(result.t_min, result.sign, state[2], state[3], PAPER)
        assert (a, b) == pytest.approx(result.ab_at_t_min, abs=1e-9)
        lam = result.lam
        expected_ab = (0.0, lam) if result.sign == result.posture_sign else (lam, 1.0)
        assert result.ab_at_t_min == pytest.approx(expected_ab)
    assert result.recoverable and result.margin == pytest.approx(
        1 - abs(OMEGA * state[0] + state[1]) / PHI)
    return result


magnitude = st.floats(1e-3, 1.0)


@settings(max_examples=30, deadline=None)
@given(s0=st.floats(0.01, 0.9), th=st.floats(0.0, 0.3), thd=st.floats(0.0, 1.5),
       h=st.sampled_from([1, -1]))
def test_same_sign_cases_1_and_8(s0, th, thd, h):
    assume(th + thd > 1e-3)
    state = [0.0, h * s0 * PHI, h * th, h * thd]
    result = check_against_universal(state, 1 if h > 0 else 8)
    assert result.sign == h and result.paper_sign == h


@settings(max_examples=20, deadline=None)
@given(s0=st.floats(0.01, 0.9), h=st.sampled_from([1, -1]), x=st.floats(-0.02, 0.02))
def test_zero_posture_cases_2_and_7(s0, h, x):
    state = [x, h * s0 * PHI - OMEGA * x, 0.0, 0.0]
    result = check_against_universal(state, 2 if h > 0 else 7)
    assert result.kind == 'STB' and result.sign == h and result.ab_at_t_min == (0.25, 0.75)


@settings(max_examples=40, deadline=None)
@given(th=st.floats(0.0, 0.3), thd=st.floats(0.0, 1.5), factor=st.floats(0.05, 3.0),
       h=st.sampled_from([1, -1]))
def test_opposite_sign_cases_3_to_6_split_on_phi_g(th, thd, factor, h):
    assume(th + thd > 1e-3)
    # Posture opposite to the push: p = -h.  The split is at |S0| = Phi G.
    theta, theta_dot = -h * th, -h * thd
    gap = threshold_gap(theta, theta_dot)
    assert gap >= 0.0
    s0 = h * factor * PHI * gap
    assume(abs(factor - 1.0) > 1e-6 and 1e-4 < abs(s0) < 0.95 * PHI)
    state = [0.0, s0, theta, theta_dot]
    beyond = factor > 1.0  # the push dominates: the sign follows the push
    if h > 0:
        expected = 3 if beyond else 4
    else:
        expected = 6 if beyond else 5
    result = check_against_universal(state, expected)
    assert result.sign == (h if beyond else -h)
    assert result.offset_threshold == pytest.approx(-result.posture_sign * PHI * gap)


@settings(max_examples=30, deadline=None)
@given(th=st.floats(0.05, 0.3), back=st.floats(0.3, 0.95), factor=st.floats(0.05, 3.0),
       p=st.sampled_from([1, -1]))
def test_region_where_the_printed_table_is_wrong(th, back, factor, p):
    # Trunk tilted by p*th but already swinging back (p*theta_dot < 0), still
    # with stopping pitch of sign p; the push goes the same way as the posture.
    theta_dot = -p * back * math.sqrt(2 * SIGMA * th)
    theta = p * th
    gap = threshold_gap(theta, theta_dot)
    assert gap < 0.0
    s0 = p * factor * PHI * (-gap)
    assume(abs(factor - 1.0) > 1e-6 and 1e-4 < abs(s0) < 0.95 * PHI)
    state = [0.0, s0, theta, theta_dot]
    result = check_against_universal(state, 1 if p > 0 else 8)
    assert result.posture_sign == p and result.paper_sign == p
    if factor < 1.0:
        assert result.sign == -p  # the universal solver overrules the printed table here
    else:
        assert result.sign == p


@settings(max_examples=60, deadline=None)
@given(s0=st.floats(-0.9, 0.9), theta=st.floats(-0.4, 0.4), theta_dot=st.floats(-2.0, 2.0))
def test_any_state_sign_agrees_with_universal(s0, theta, theta_dot):
    assume(abs(s0) > 1e-4 and abs(theta) + abs(theta_dot) > 1e-4)
    state = [0.0, s0 * PHI, theta, theta_dot]
    result = classify_disturbance(state, PAPER)
    assert 1 <= result.case <= 8 and result.kind == 'UTB'
    assert result.sign == solve_universal(state, PAPER).sign


def test_pure_posture_and_undisturbed():
    atb = classify_disturbance([0.0, 0.0, 0.0, 1.0], PAPER)
    assert atb.kind == 'ATB' and atb.case == 1 and atb.sign == 1
    none = classify_disturbance([0.0, 0.0, 0.0, 0.0], PAPER)
    assert none.case == 0 and none.kind is None and none.recoverable
    far = classify_disturbance([0.0, 2 * PHI, 0.0, 0.0], PAPER)
    assert not far.recoverable and far.margin == pytest.approx(-1.0)


def test_mixed_sign_x_and_x_dot_use_s0():
    # x0 > 0 but x_dot0 < 0 with S0 < 0: a backward disturbance (case 7).
    state = [0.02, -0.3, 0.0, 0.0]
    assert OMEGA * 0.02 - 0.3 < 0
    assert classify_disturbance(state, PAPER).case == 7


def test_tolerances_and_errors():
    state = [0.0, 0.2, 1e-6, -1e-6]
    assert classify_disturbance(state, PAPER).kind == 'UTB'
    loose = classify_disturbance(state, PAPER, theta_tol=1e-5, theta_dot_tol=1e-5)
    assert loose.kind == 'STB' and loose.case == 2
    assert classify_disturbance([0.0, 1e-9, 0.1, 0.0], PAPER, offset_tol=1e-6).kind == 'ATB'
    with pytest.raises(InvalidParameter, match='theta_tol'):
        classify_disturbance(state, PAPER, theta_tol=-1.0)
    with pytest.raises(InvalidState, match='x'):
        classify_disturbance([float('nan'), 0, 0, 0], PAPER)


def test_eq28_is_wrong_for_opposite_sign_theta_and_theta_dot():
    theta0, theta_dot0 = 0.3, -1.0  # tilted forward, moving back; p = +1
    t_min = posture_t_min(theta0, theta_dot0, SIGMA)
    eq28 = (abs(theta_dot0) + math.sqrt(4 * SIGMA * abs(theta0) + 2 * theta_dot0 ** 2)) / SIGMA
    assert eq28 > t_min * 1.2
    a, b = switch_fractions(t_min, 1, theta0, theta_dot0, PAPER)
    assert a == pytest.approx(0.0, abs=1e-12) and 0.0 <= b <= 1.0
