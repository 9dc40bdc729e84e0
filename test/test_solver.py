"""Tests of solver: exactness, the paper's figures, the universal solver, errors."""

import math

from hip_reflex import (InvalidParameter, InvalidState, LipfmParams, LipfmState, posture_lambda,
                        posture_sign, posture_t_min, pratt_duration, propagate, solve_primitive,
                        solve_universal, stable_offset, stb_duration, switch_fractions,
                        UnrecoverableDisturbance)
from hip_reflex.model.posture import offset_gap
from hip_reflex.planning.solver import default_max_duration
from hypothesis import assume, given, settings, strategies as st
import numpy as np
import pytest
from test_lipfm_ivp import integrate_ivp

# Fig. 3 / Fig. 5 parameters of the paper (J = 0.8 from Fig. 5's caption).
PAPER = LipfmParams(mass=10.0, com_height=0.4, inertia=0.8, tau_max=20.0, gravity=9.8)
# The simulated biped of docs/simulation.md (trunk + legs).
ROBOT = LipfmParams(mass=21.8, com_height=0.4, inertia=1.6, tau_max=20.0, gravity=9.81)

EXACT = 1e-9


def end_residual(state, params, prim):
    end = propagate(state, params, prim, prim.T)
    return abs(stable_offset(end, params)), abs(end.theta), abs(end.theta_dot)


def make_state(params, s0_frac, theta, theta_dot, x):
    """State with stable offset ``s0_frac * Phi`` and CoM offset ``x``."""
    return LipfmState(x, s0_frac * params.phi - params.omega * x, theta, theta_dot)


# --- the paper's figures ---------------------------------------------------


def test_fig3_stb_duration_and_fractions():
    prim = solve_primitive([0.0, -0.15, 0.0, 0.0], PAPER)
    assert prim.kind == 'STB' and prim.sign == -1
    assert round(prim.T, 3) == 0.496  # the paper's value
    assert prim.T == pytest.approx(0.495562, abs=1e-6)
    assert prim.a == pytest.approx(0.25, abs=1e-15) and prim.b == pytest.approx(0.75, abs=1e-15)
    # Corrected Eq. (17): S0 e^{wT} - sgn Phi (e^{wT} - 2e^{3wT/4} + 2e^{wT/4} - 1) = 0.
    w, phi, T = PAPER.omega, PAPER.phi, prim.T
    s0 = -0.15
    eq17 = s0 * math.exp(w * T) + phi * (math.exp(w * T) - 2 * math.exp(0.75 * w * T)
                                         + 2 * math.exp(0.25 * w * T) - 1)
    assert abs(eq17) < 1e-12
    # ... and the printed Eq. (17) (2e^{3wT/4} twice) is not satisfied by it.
    printed = s0 * math.exp(w * T) + phi * (math.exp(w * T) - 1)
    assert abs(printed) > 0.1
    assert max(end_residual([0.0, -0.15, 0.0, 0.0], PAPER, prim)) <= EXACT


@settings(max_examples=50, deadline=None)
@given(c=st.floats(1e-9, 0.999))
def test_stb_quartic_in_u(c):
    T = stb_duration(c * PAPER.phi, PAPER)
    u = math.exp(-PAPER.omega * T / 4)
    assert (1 - u) ** 3 * (1 + u) == pytest.approx(c, rel=1e-12, abs=1e-15)


def test_fig5_atb_value_and_its_disagreement_with_the_paper():
    state = [0.0, 0.0, 0.0, 1.0]
    prim = solve_primitive(state, PAPER)
    assert prim.kind == 'ATB' and prim.sign == 1
    # Our verified value; the paper reports T = 0.658 s (docs/paper_notes.md).
    assert prim.T == pytest.approx(0.498299, abs=1e-6)
    assert abs(prim.T - 0.658) > 0.15
    assert max(end_residual(state, PAPER, prim)) <= EXACT
    ivp = integrate_ivp(state, PAPER, prim, prim.T)
    assert abs(PAPER.omega * ivp[0] + ivp[1]) < 1e-8 and np.all(np.abs(ivp[2:]) < 1e-8)


def test_t_min_is_a_zero_edge_and_lambda_corrects_eq26():
    sigma = PAPER.sigma
    for theta0, theta_dot0 in ((0.0, 1.0), (0.3, 0.5), (-0.2, -1.5), (0.4, 0.0)):
        p = posture_sign(theta0, theta_dot0, sigma)
        t_min = posture_t_min(theta0, theta_dot0, sigma)
        # Eq. (28) for same-sign postures.
        eq28 = (abs(theta_dot0) + math.sqrt(4 * sigma * abs(theta0) + 2 * theta_dot0 ** 2)) / sigma
        assert t_min == pytest.approx(eq28, rel=1e-14)
        a, b = switch_fractions(t_min, p, theta0, theta_dot0, PAPER)
        lam = posture_lambda(theta0, theta_dot0, sigma)
        assert a == pytest.approx(0.0, abs=1e-12)
        assert b == pytest.approx(lam, abs=1e-12)
        # The other sign gives the same bang-bang as (lambda, 1).
        a2, b2 = switch_fractions(t_min, -p, theta0, theta_dot0, PAPER)
        assert (a2, b2) == pytest.approx((lam, 1.0), abs=1e-12)
        # Just below T_min neither sign is feasible.
        for sign in (1, -1):
            a3, b3 = switch_fractions(t_min * (1 - 1e-6), sign, theta0, theta_dot0, PAPER)
            assert not (0.0 <= a3 <= b3 <= 1.0)
        # Eq. (26) as printed differs unless theta_dot0 = 0.
        root = math.sqrt(4 * sigma * abs(theta0) + 2 * theta_dot0 ** 2)
        eq26 = (abs(theta_dot0) + root) / (abs(theta_dot0) + 2 * root)
        assert (abs(eq26 - lam) < 1e-12) == (theta_dot0 == 0.0)


def test_atb_at_t_min_has_a_zero_b_lambda():
    # Choose S0 so that the root sits exactly at T_min: S0 = -p Phi G.
    theta0, theta_dot0 = 0.1, 0.8
    p = posture_sign(theta0, theta_dot0, PAPER.sigma)
    t_min = posture_t_min(theta0, theta_dot0, PAPER.sigma)
    lam = posture_lambda(theta0, theta_dot0, PAPER.sigma)
    s0 = -p * PAPER.phi * offset_gap(PAPER.omega, t_min, lam)
    prim = solve_primitive([0.0, s0, theta0, theta_dot0], PAPER, kind='UTB')
    assert prim.T == pytest.approx(t_min, rel=1e-12)
    assert prim.sign == p and prim.a == pytest.approx(0.0, abs=1e-10)
    assert prim.b == pytest.approx(lam, abs=1e-10)


@pytest.mark.parametrize('s0', [0.3, -0.05, 0.9])
def test_pratt_single_bang(s0):
    state = [0.0, s0, 0.0, 0.0]
    prim = solve_primitive(state, PAPER, kind='PRATT')
    T = math.log(PAPER.phi / (PAPER.phi - abs(s0))) / PAPER.omega
    assert prim.T == pytest.approx(T, rel=1e-14) and pratt_duration(s0, PAPER) == prim.T
    assert prim.sign == (1 if s0 > 0 else -1) and (prim.a, prim.b) == (1.0, 1.0)
    end = propagate(state, PAPER, prim, prim.T)
    assert abs(stable_offset(end, PAPER)) <= EXACT
    assert end.theta_dot == pytest.approx(prim.sign * PAPER.sigma * T, rel=1e-13)
    assert end.theta == pytest.approx(prim.sign * PAPER.sigma * T * T / 2, rel=1e-13)


# --- exactness over the recoverable region ----------------------------------

margins = st.one_of(st.floats(-0.95, 0.95), st.floats(0.9, 0.97), st.floats(-0.97, -0.9),
                    st.floats(-1e-6, 1e-6), st.just(0.0))
pitches = st.one_of(st.floats(-0.4, 0.4), st.floats(-1e-7, 1e-7), st.just(0.0))
rates = st.one_of(st.floats(-2.0, 2.0), st.floats(-1e-7, 1e-7), st.just(0.0))


@settings(max_examples=250, deadline=None)
@given(frac=margins, theta=pitches, theta_dot=rates, x=st.floats(-0.03, 0.03),
       params=st.sampled_from([PAPER, ROBOT]))
def test_exact_end_state_and_bounded_torque(frac, theta, theta_dot, x, params):
    state = make_state(params, frac, theta, theta_dot, x)
    try:
        prim = solve_primitive(state, params, kind='UTB')
    except UnrecoverableDisturbance as err:
        # Only the duration bound may refuse a state with |S0| < Phi here.
        assert err.reason == 'duration_limit'
        assert err.limit == pytest.approx(default_max_duration(params))
        return
    assert 0.0 <= prim.a <= prim.b <= 1.0 and prim.T >= 0.0
    assert max(end_residual(state, params, prim)) <= EXACT
    times = np.linspace(-0.1, prim.T + 0.1, 301)
    assert np.all(np.abs(prim.torque(times)) <= params.tau_max)
    # T is never below the minimum posture-recovery time.
    assert prim.T >= posture_t_min(theta, theta_dot, params.sigma) * (1 - 1e-12)


@settings(max_examples=40, deadline=None)
@given(frac=st.floats(-0.9, 0.9), theta=st.floats(-0.3, 0.3), theta_dot=st.floats(-1.5, 1.5),
       x=st.floats(-0.02, 0.02))
def test_end_state_by_independent_integration(frac, theta, theta_dot, x):
    state = make_state(PAPER, frac, theta, theta_dot, x)
    prim = solve_primitive(state, PAPER, kind='UTB')
    assume(prim.T > 1e-3)
    ref = integrate_ivp(state.as_array(), PAPER, prim, prim.T)
    mine = propagate(state, PAPER, prim, prim.T).as_array()
    # solve_ivp at rtol 1e-12 carries ~1e-12 relative error, amplified by e^{wT}.
    tol = 1e-10 * math.exp(PAPER.omega * prim.T)
    assert np.all(np.abs(ref - mine) <= tol), (ref, mine)
    assert abs(PAPER.omega * ref[0] + ref[1]) <= tol + EXACT
    assert abs(ref[2]) <= tol + EXACT and abs(ref[3]) <= tol + EXACT


def resolvable(lo, hi):
    """Zero or values the reference's grid (T >= 1e-6 T_max) resolves."""
    return st.just(0.0) | st.floats(lo, hi).filter(lambda v: abs(v) > 1e-4)


@settings(max_examples=60, deadline=None)
@given(frac=resolvable(-0.9, 0.9), theta=resolvable(-0.4, 0.4),
       theta_dot=resolvable(-2.0, 2.0), params=st.sampled_from([PAPER, ROBOT]))
def test_fast_solver_equals_universal_reference(frac, theta, theta_dot, params):
    state = make_state(params, frac, theta, theta_dot, 0.0)
    assume(frac != 0.0 or theta != 0.0 or theta_dot != 0.0)
    try:
        ref = solve_universal(state, params)
    except UnrecoverableDisturbance as err:
        with pytest.raises(UnrecoverableDisturbance) as mine:
            solve_primitive(state, params, kind='UTB')
        assert mine.value.reason == err.reason
        return
    prim = solve_primitive(state, params, kind='UTB')
    assert prim.sign == ref.sign
    assert prim.T == pytest.approx(ref.T, rel=1e-9, abs=1e-12)
    assert prim.a == pytest.approx(ref.a, abs=1e-8) and prim.b == pytest.approx(ref.b, abs=1e-8)


@settings(max_examples=40, deadline=None)
@given(frac=st.floats(-0.7, 0.7), theta=st.floats(-0.3, 0.3), theta_dot=st.floats(-1.5, 1.5),
       when=st.floats(0.02, 0.98))
def test_replanning_mid_primitive_continues_the_same_profile(frac, theta, theta_dot, when):
    state = make_state(PAPER, frac, theta, theta_dot, 0.0)
    prim = solve_primitive(state, PAPER, kind='UTB')
    assume(prim.T > 0.05)
    t = when * prim.T
    again = solve_primitive(propagate(state, PAPER, prim, t), PAPER, kind='UTB')
    # The remainder is the unique solution; near a feasibility boundary the
    # root is flat, so timing agrees to ~1e-4 T, far below a control tick.
    assert again.T == pytest.approx(prim.T - t, abs=1e-4 * prim.T)
    assert max(end_residual(propagate(state, PAPER, prim, t), PAPER, again)) <= EXACT
    s = np.linspace(0.0, again.T, 500)
    switches = np.concatenate([np.array(prim.switch_times()) - t, again.switch_times(), [0.0]])
    away = np.min(np.abs(s[:, None] - switches[None, :]), axis=1) > 2e-4 * prim.T
    assert np.array_equal(again.torque(s[away]), prim.torque(t + s[away]))


def test_zero_state_gives_an_empty_primitive():
    prim = solve_primitive([0.0, 0.0, 0.0, 0.0], PAPER, kind='UTB')
    assert prim.T == 0.0 and prim.torque(0.0) == 0.0


def test_switching_curve_single_bang():
    # theta0 = theta_dot0^2 / (2 sigma), theta_dot0 < 0: a single positive bang restores it.
    theta_dot0 = -1.0
    theta0 = theta_dot0 ** 2 / (2 * PAPER.sigma)
    t_min = posture_t_min(theta0, theta_dot0, PAPER.sigma)
    assert t_min == pytest.approx(1.0 / PAPER.sigma, rel=1e-14)
    state = [0.0, 0.0, theta0, theta_dot0]
    prim = solve_primitive(state, PAPER, kind='UTB')
    assert max(end_residual(state, PAPER, prim)) <= EXACT


# --- kinds and unrecoverable states ---------------------------------------


def test_auto_kinds():
    assert solve_primitive([0.0, 0.1, 0.0, 0.0], PAPER).kind == 'STB'
    assert solve_primitive([0.0, 0.0, 0.1, 0.0], PAPER).kind == 'ATB'
    assert solve_primitive([0.0, 0.1, 0.1, 0.0], PAPER).kind == 'UTB'
    utb = solve_primitive([0.0, 0.1, 0.0, 0.0], PAPER, kind='UTB')
    stb = solve_primitive([0.0, 0.1, 0.0, 0.0], PAPER, kind='STB')
    assert (utb.T, utb.a, utb.b) == pytest.approx((stb.T, stb.a, stb.b), rel=1e-13)
    with pytest.raises(InvalidState, match='STB needs'):
        solve_primitive([0.0, 0.1, 0.01, 0.0], PAPER, kind='STB')
    with pytest.raises(InvalidState, match='ATB needs S0 = 0'):
        solve_primitive([0.0, 0.1, 0.01, 0.0], PAPER, kind='ATB')


@pytest.mark.parametrize('kind', ['STB', 'UTB', 'PRATT', 'auto'])
@pytest.mark.parametrize('frac', [1.0, 1.2, -1.0, -3.0])
def test_capture_limit(kind, frac):
    state = [0.0, frac * PAPER.phi, 0.0, 0.0]
    with pytest.raises(UnrecoverableDisturbance, match='Eq. 13') as err:
        solve_primitive(state, PAPER, kind=kind)
    assert err.value.reason == 'capture_limit'
    assert err.value.value == pytest.approx(abs(frac) * PAPER.phi)
    assert err.value.limit == PAPER.phi
    assert err.value.amount == pytest.approx((abs(frac) - 1) * PAPER.phi)
    assert err.value.margin == pytest.approx(1 - abs(frac))
    assert not isinstance(err.value, ValueError)  # a control outcome, not bad input


def test_duration_limit_near_phi_and_for_large_posture():
    with pytest.raises(UnrecoverableDisturbance) as err:
        solve_primitive([0.0, 0.999 * PAPER.phi, 0.0, 0.0], PAPER)
    assert err.value.reason == 'duration_limit' and err.value.margin == pytest.approx(0.001)
    assert err.value.value > err.value.limit
    # The same push is accepted when a longer primitive is allowed.
    prim = solve_primitive([0.0, 0.999 * PAPER.phi, 0.0, 0.0], PAPER, max_duration=20.0)
    assert prim.T > default_max_duration(PAPER)
    with pytest.raises(UnrecoverableDisturbance, match='T_min') as err:
        solve_primitive([0.0, 0.0, 3.0, 5.0], PAPER, max_duration=0.5)
    assert err.value.reason == 'duration_limit'
    assert err.value.value == pytest.approx(posture_t_min(3.0, 5.0, PAPER.sigma))
    with pytest.raises(UnrecoverableDisturbance, match='in time'):
        solve_primitive([0.0, 0.5, 0.1, 0.1], PAPER, max_duration=0.3)


@pytest.mark.parametrize('kind', ['STB', 'UTB', 'auto'])
@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_s0_within_rounding_of_phi_is_refused_not_a_math_error(kind, sign):
    # Found by the capture-map sweep: Newton on (1-u)^3 (1+u) = |S0|/Phi can
    # land on u <= 0 when |S0|/Phi is one ulp below 1.
    s0 = sign * math.nextafter(PAPER.phi, 0.0)
    with pytest.raises(UnrecoverableDisturbance) as err:
        solve_primitive([0.0, s0, 0.0, 0.0], PAPER, kind=kind)
    assert err.value.reason in ('duration_limit', 'capture_limit')


@pytest.mark.parametrize('state, name', [
    ([float('nan'), 0, 0, 0], 'x'), ([0, float('inf'), 0, 0], 'x_dot'),
    ([0, 0, 'a', 0], 'theta'), ([0, 0, 0, None], 'theta_dot'), ([0, 0, 0], '4 entries'),
    (np.zeros(5), '4 entries'), ('abcd', 'state'), (3.0, 'state'),
])
def test_bad_states_raise_naming_the_value(state, name):
    with pytest.raises(InvalidState, match=name):
        solve_primitive(state, PAPER)


def test_bad_arguments_raise():
    with pytest.raises(InvalidParameter, match='kind'):
        solve_primitive([0, 0.1, 0, 0], PAPER, kind='XTB')
    with pytest.raises(InvalidParameter, match='params'):
        solve_primitive([0, 0.1, 0, 0], {'mass': 1.0})
    for bad in (0.0, -1.0, float('nan'), 'x'):
        with pytest.raises(InvalidParameter, match='max_duration'):
            solve_primitive([0, 0.1, 0, 0], PAPER, max_duration=bad)
    with pytest.raises(InvalidParameter, match='theta_max'):
        solve_primitive([0, 0.1, 0, 0], PAPER, theta_max=float('nan'))
    with pytest.raises(InvalidParameter, match='mu'):
        solve_primitive([0, 0.1, 0, 0], PAPER, mu=-0.5)
    with pytest.raises(InvalidParameter, match='sign'):
        switch_fractions(0.5, 0, 0.1, 0.1, PAPER)


def test_g_increases_on_the_feasible_set():
    """
    g_s(T) increases on [T_min, inf) for both signs (uniqueness, docs/paper_notes.md 2).

    In units omega = sigma = 1 the residual depends only on the normalised
    posture (omega^2 theta0 / sigma, omega theta_dot0 / sigma) and omega T.

    """
    from hip_reflex.planning.batch import _residual
    grid = np.linspace(-4.0, 4.0, 41)
    for u in grid:
        for v in grid:
            p = posture_sign(u, v, 1.0)
            if p == 0:
                continue
            T = posture_t_min(u, v, 1.0) + np.linspace(0.0, 16.0, 1500)
            for sign in (1, -1):
                h = _residual(T, 0.0, sign * u, sign * v, 1.0, 1.0)[0]
                assert np.all(np.diff(-h) > -1e-13), (u, v, sign)
                # ... and Eq. (20) is feasible there (independently of _residual).
                Tp = T[T > 0.0]
                m_term = 0.5 + sign * v / (2.0 * Tp)
                assert np.all(m_term > -1e-9)
                # M = 0 (a single bang on the switching curve) leaves a free.
                Tp, m_term = Tp[m_term > 1e-9], m_term[m_term > 1e-9]
                n_term = 0.5 + (sign * u + sign * v * Tp) / (Tp * Tp)
                a = 1.0 - n_term / (2.0 * m_term) - 0.5 * m_term
                assert np.all(a >= -1e-7) and np.all(a + m_term <= 1.0 + 1e-7)


@settings(max_examples=60, deadline=None)
@given(frac=st.floats(0.93, 0.995), sign=st.sampled_from([1, -1]), theta=st.floats(-0.2, 0.2),
       theta_dot=st.floats(-1.0, 1.0))
def test_near_phi_accuracy_follows_the_conditioning_bound(frac, sign, theta, theta_dot):
    # Beyond the default duration bound the solver still works when allowed
    # to; the end offset then degrades like eps * Phi * e^{omega T} (solver.py).
    state = [0.0, sign * frac * PAPER.phi, theta, theta_dot]
    prim = solve_primitive(state, PAPER, kind='UTB', max_duration=50.0)
    s_end, theta_end, theta_dot_end = end_residual(state, PAPER, prim)
    growth = math.exp(PAPER.omega * prim.T)
    assert s_end <= 1e-15 * PAPER.phi * growth + EXACT
    assert theta_end <= EXACT and theta_dot_end <= EXACT
