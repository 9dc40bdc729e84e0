"""The model limit and the bisection of :mod:`hip_reflex.eval.sweep_margin` (no SEA episodes)."""

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.eval import sweep_margin as bench
from hip_reflex.planning.solver import solve_primitive
from hypothesis import given, settings, strategies as st
import pytest


@settings(max_examples=50, deadline=None)
@given(limit=st.floats(0.0, 1.0), iterations=st.integers(1, 30))
def test_bisection_brackets_a_step_predicate(limit, iterations):
    """The answer is true, at most ``(hi - lo) / 2**n`` below the limit, and n calls made."""
    calls = []

    def below(v):
        calls.append(v)
        return v <= limit

    found = bench.bisect_largest(below, 0.0, 1.0, iterations)
    assert len(calls) == iterations
    assert 0.0 <= found <= limit
    assert limit - found <= 2.0 ** -iterations


def test_bisection_all_true_and_all_false():
    assert bench.bisect_largest(lambda v: True, 0.0, 2.0, 3) == pytest.approx(2.0 * 7 / 8)
    assert bench.bisect_largest(lambda v: False, 0.0, 2.0, 3) == 0.0


def test_bisection_rejects_bad_input():
    with pytest.raises(ValueError, match='lo=1.0'):
        bench.bisect_largest(bool, 1.0, 1.0, 3)
    with pytest.raises(ValueError, match='iterations must be .* got 0'):
        bench.bisect_largest(bool, 0.0, 1.0, 0)


@pytest.mark.parametrize('push, index', [('x_dot', 1), ('theta_dot', 3)])
def test_model_limit_is_the_edge_of_solve_primitive(push, index):
    """Just below the limit the solver succeeds with theta_max, just above it raises."""
    limit = bench.model_limit(push)
    assert limit > 0.0
    state = [0.0, 0.0, 0.0, 0.0]
    state[index] = limit * (1.0 - 1e-6)
    solve_primitive(state, IDENTIFIED, theta_max=bench.THETA_MAX)
    state[index] = limit * (1.0 + 1e-6)
    with pytest.raises(UnrecoverableDisturbance):
        solve_primitive(state, IDENTIFIED, theta_max=bench.THETA_MAX)


def test_com_push_limit_is_below_phi_and_a_looser_pitch_limit_raises_it():
    """Eq. 13 caps x_dot0 at Phi; relaxing theta_max cannot shrink either limit."""
    assert bench.model_limit('x_dot') < IDENTIFIED.phi
    for push in bench.PUSHES:
        assert bench.model_limit(push, theta_max=2.0) >= bench.model_limit(push)
    assert bench.model_limit('theta_dot', theta_max=2.0) > bench.model_limit('theta_dot')


def test_unknown_push_is_rejected():
    with pytest.raises(ValueError, match="'y_dot'"):
        bench.model_feasible('y_dot', 0.1)
