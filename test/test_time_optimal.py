"""Tests of the least recovery time on the LIPFM (a linear programme over bounded torques)."""

import math

from hip_reflex.control.control_defaults import IDENTIFIED, THETA_MAX, tuned_gain
from hip_reflex.control.lqr_settling import lqr_settling_time
from hip_reflex.errors import InvalidParameter, InvalidState
from hip_reflex.eval.recovery import RECOVERY
from hip_reflex.eval.sweep_margin import model_limit
from hip_reflex.planning.solver import solve_primitive
from hip_reflex.planning.time_optimal import least_recovery_time
import pytest

PARAMS = IDENTIFIED
STEP = 0.02  # [s] coarse for speed; the bound is accurate to about one step
#: The user's push directions (x_dot [m/s], theta_dot [rad/s]) per unit size.
DIRECTIONS = {'STB': (1.0, 0.0), 'ATB': (0.0, 1.0), 'UTB': (0.4, 1.0)}


def push(name, fraction):
    """Return the state of a push of ``fraction`` of the model's limit in direction ``name``."""
    direction = DIRECTIONS[name]
    size = fraction * model_limit(direction)
    return (0.0, size * direction[0], 0.0, size * direction[1])


def least(state, **kwargs):
    return least_recovery_time(state, PARAMS, RECOVERY, theta_max=THETA_MAX, step=STEP,
                               **kwargs)


def test_a_robot_at_rest_is_recovered_at_once():
    assert least((0.0, 0.0, 0.0, 0.0)) == 0.0
    # Inside the box and drifting out (S grows like e^{omega t}): it can be kept.
    assert least((0.0, 0.003, 0.0, 0.0)) == 0.0


def test_inside_the_box_is_not_always_recovered():
    """Removing an offset S turns the trunk: from 8 mm/s the box must be left for a while."""
    state = (0.0, 0.008, 0.0, 0.0)
    assert abs(PARAMS.omega * state[0] + state[1]) < RECOVERY[0]
    long_hold = least(state, hold=1.5)
    assert long_hold >= 2 * STEP
    assert least(state, hold=0.5) >= long_hold  # a longer certificate can only help


@pytest.mark.parametrize('name', sorted(DIRECTIONS))
def test_no_admissible_controller_is_faster(name):
    """The full-torque primitive and the saturated LQR are admissible: neither beats the bound."""
    state = push(name, 0.6)
    bound = least(state)
    assert 0.0 < bound < math.inf
    primitive = solve_primitive(state, PARAMS, 'UTB', theta_max=THETA_MAX)
    assert bound <= primitive.T + STEP
    lqr = lqr_settling_time(state, PARAMS, tuned_gain(), RECOVERY, step=0.002)
    assert bound <= lqr + STEP
    assert bound < 0.9 * lqr  # the bound is a real reference, not the LQR again


@pytest.mark.parametrize('name', sorted(DIRECTIONS))
def test_the_bound_is_above_what_each_channel_alone_needs(name):
    """
    Lower bounds from one channel at a time, by hand.

    ``S_dot = omega S - tau / (m z0)`` with ``tau = tau_max`` throughout brings
    ``S0`` to the box in ``ln((S_eq - box) / (S_eq - S0)) / omega``, ``S_eq =
    tau_max / (m z0 omega)``; ``theta_dot`` falls at most at ``tau_max / J``.
    """
    state = push(name, 0.8)
    s0 = PARAMS.omega * state[0] + state[1]
    s_eq = PARAMS.tau_max / (PARAMS.mass * PARAMS.com_height * PARAMS.omega)
    t_s = (math.log((s_eq - RECOVERY[0]) / (s_eq - s0)) / PARAMS.omega
           if s0 > RECOVERY[0] else 0.0)
    t_rate = max(0.0, (state[3] - RECOVERY[2]) * PARAMS.inertia / PARAMS.tau_max)
    bound = least(state)
    assert bound >= max(t_s, t_rate) - STEP
    assert bound > 0.5  # and it is not one of them alone: both channels must come to rest


@pytest.mark.parametrize('name', sorted(DIRECTIONS))
def test_it_grows_with_the_push_and_ends_at_the_capture_limit(name):
    """Finite up to the model's limit under the pitch limit (an independent check of it)."""
    times = [least(push(name, f)) for f in (0.4, 0.6, 0.8, 0.98)]
    assert times == sorted(times) and times[0] < times[-1] < math.inf
    assert least(push(name, 1.1)) == math.inf


def test_the_pitch_limit_binds():
    state = push('ATB', 0.98)
    assert least(state) < math.inf
    assert least_recovery_time(state, PARAMS, RECOVERY, theta_max=0.5, step=STEP) == math.inf
    assert least_recovery_time((0.0, 0.0, 0.6, 0.0), PARAMS, RECOVERY, theta_max=0.5,
                               step=STEP) == math.inf


def test_a_finer_grid_agrees_to_about_a_step():
    state = push('UTB', 0.6)
    assert least(state) == pytest.approx(
        least_recovery_time(state, PARAMS, RECOVERY, theta_max=THETA_MAX, step=0.01),
        abs=STEP)


@pytest.mark.parametrize('kwargs, message', [
    ({'box': (0.01, 0.01)}, 'box must be 3 bounds'),
    ({'box': (0.01, -0.01, 0.05)}, 'box[1] must be > 0'),
    ({'box': (0.01, float('nan'), 0.05)}, 'box[1] must be finite'),
    ({'step': 0.0}, 'step must be > 0'),
    ({'hold': 0.001}, 'hold (0.001 s) must be >= step'),
    ({'horizon': float('inf')}, 'horizon must be finite'),
    ({'theta_max': -1.0}, 'theta_max must be > 0'),
    ({'params': 'robot'}, 'params must be a LipfmParams'),
])
def test_bad_arguments_are_refused_by_name(kwargs, message):
    args = {'box': RECOVERY, 'params': PARAMS, 'step': STEP}
    args.update(kwargs)
    with pytest.raises(InvalidParameter) as error:
        least_recovery_time((0.0, 0.1, 0.0, 0.0), args.pop('params'), args.pop('box'), **args)
    assert message in str(error.value)


def test_a_bad_state_is_refused_by_name():
    with pytest.raises(InvalidState, match='x_dot must be finite'):
        least((0.0, float('nan'), 0.0, 0.0))
