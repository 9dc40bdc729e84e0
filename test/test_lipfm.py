"""Tests of hip_reflex.model.lipfm: parameters, state, stable offset and exact propagation."""

import math
import subprocess
import sys

from hip_reflex import (advance_constant_torque, InvalidParameter, InvalidState, LipfmParams,
                        LipfmState, Primitive, propagate, stable_offset)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from test_lipfm_ivp import integrate_ivp, integrate_segments

PAPER = LipfmParams(mass=10.0, com_height=0.4, inertia=0.8, tau_max=20.0, gravity=9.8)


def test_derived_parameters_closed_form():
    assert PAPER.omega == pytest.approx(math.sqrt(9.8 / 0.4), rel=1e-15)
    assert PAPER.phi == pytest.approx(20.0 / (10.0 * 0.4 * math.sqrt(24.5)), rel=1e-15)
    assert PAPER.sigma == pytest.approx(25.0, rel=1e-15)
    assert LipfmParams(1.0, 1.0, 1.0, 1.0).gravity == 9.81


@pytest.mark.parametrize('field', ['mass', 'com_height', 'inertia', 'tau_max', 'gravity'])
@pytest.mark.parametrize('bad', [float('nan'), float('inf'), -1.0, 0.0, 'x', None, True,
                                 np.array([1.0, 2.0]), [1.0]])
def test_params_reject_bad_values_naming_them(field, bad):
    kwargs = {'mass': 10.0, 'com_height': 0.4, 'inertia': 0.8, 'tau_max': 20.0, 'gravity': 9.8}
    kwargs[field] = bad
    with pytest.raises(InvalidParameter, match=field):
        LipfmParams(**kwargs)


def test_params_frozen():
    with pytest.raises(AttributeError):
        PAPER.mass = 3.0


def test_state_validation_and_conversion():
    s = LipfmState(0.01, -0.1, 0.2, 0.3)
    assert s.as_array().tolist() == [0.01, -0.1, 0.2, 0.3]
    assert LipfmState.from_sequence(np.array([1, 2, 3, 4])) == LipfmState(1.0, 2.0, 3.0, 4.0)
    for bad, name in ((float('nan'), 'x'), (float('inf'), 'x')):
        with pytest.raises(InvalidState, match=name):
            LipfmState(bad, 0.0, 0.0, 0.0)
    with pytest.raises(InvalidState, match='theta_dot'):
        LipfmState(0.0, 0.0, 0.0, '1')
    with pytest.raises(InvalidState, match='4 entries'):
        LipfmState.from_sequence([1.0, 2.0, 3.0])
    with pytest.raises(InvalidState, match='4 entries'):
        LipfmState.from_sequence(np.zeros((2, 2)))
    with pytest.raises(InvalidState):
        LipfmState.from_sequence('abcd')
    with pytest.raises(InvalidState):
        stable_offset(5.0, PAPER)


def test_stable_offset_eq6():
    assert stable_offset([0.02, -0.15, 0.0, 0.0], PAPER) == pytest.approx(
        math.sqrt(24.5) * 0.02 - 0.15, rel=1e-15)
    with pytest.raises(InvalidParameter, match='params'):
        stable_offset([0, 0, 0, 0], {'mass': 1})


def test_import_pulls_no_ros_or_heavy_modules():
    code = ('import sys, hip_reflex; '
            "print(sorted(m for m in ('rclpy', 'pybullet', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == '[]'


finite = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(x=finite, xd=finite, th=finite, thd=finite, tau=st.floats(-30, 30), dt=st.floats(0, 1.5))
def test_constant_torque_matches_solve_ivp(x, xd, th, thd, tau, dt):
    got = advance_constant_torque([x, xd, th, thd], PAPER, tau, dt).as_array()
    ref = integrate_segments([x, xd, th, thd], [(dt, tau)], PAPER.mass, PAPER.com_height,
                             PAPER.inertia, PAPER.gravity, dt)
    scale = 1.0 + np.abs(ref)
    assert np.all(np.abs(got - ref) <= 1e-9 * scale), (got, ref)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-0.05, 0.05), xd=st.floats(-0.5, 0.5), th=finite, thd=st.floats(-2, 2),
       sign=st.sampled_from([1, -1]), T=st.floats(0.05, 1.5), a=st.floats(0, 1),
       db=st.floats(0, 1), frac=st.floats(0, 1.6))
def test_propagate_matches_solve_ivp_including_after_T(x, xd, th, thd, sign, T, a, db, frac):
    b = a + (1.0 - a) * db
    prim = Primitive('UTB', sign, T, a, b, 20.0)
    t = frac * T
    got = propagate([x, xd, th, thd], PAPER, prim, t).as_array()
    ref = integrate_ivp([x, xd, th, thd], PAPER, prim, t)
    assert np.all(np.abs(got - ref) <= 1e-9 * (1.0 + np.abs(ref))), (got, ref)


def test_propagate_array_equals_scalar_and_segments_are_continuous():
    prim = Primitive('UTB', -1, 0.6, 0.2, 0.7, 20.0)
    s0 = [0.01, -0.1, 0.05, 0.4]
    times = np.array([0.0, 0.05, 0.12, 0.12 + 1e-12, 0.3, 0.42, 0.5, 0.6, 0.9, 3.0])
    arr = propagate(s0, PAPER, prim, times)
    assert arr.shape == (times.size, 4)
    for t, row in zip(times, arr):
        np.testing.assert_allclose(row, propagate(s0, PAPER, prim, float(t)).as_array(),
                                   rtol=1e-13, atol=1e-15)
    for t_switch in prim.switch_times():
        before = propagate(s0, PAPER, prim, t_switch * (1 - 1e-13)).as_array()
        after = propagate(s0, PAPER, prim, t_switch).as_array()
        np.testing.assert_allclose(before, after, atol=1e-10)
    assert propagate(s0, PAPER, prim, 0.0) == LipfmState(*s0)


def test_propagate_after_T_has_zero_torque():
    prim = Primitive('UTB', 1, 0.4, 0.25, 0.75, 20.0)
    s0 = [0.0, 0.1, 0.0, 0.0]
    at_t = propagate(s0, PAPER, prim, 0.4)
    later = propagate(s0, PAPER, prim, 1.1)
    np.testing.assert_allclose(later.as_array(),
                               advance_constant_torque(at_t, PAPER, 0.0, 0.7).as_array(),
                               rtol=1e-13, atol=1e-15)
    assert later.theta_dot == pytest.approx(at_t.theta_dot, abs=1e-15)


def test_propagate_stable_orbit_decays_without_overflow():
    prim = Primitive('UTB', 1, 0.0, 0.25, 0.75, 20.0)
    w = PAPER.omega
    far = propagate([0.02, -0.02 * w, 0.0, 0.0], PAPER, prim, 500.0)
    assert abs(far.x) < 1e-300 + 1e-12 and math.isfinite(far.x_dot)


def test_propagate_rejects_bad_time_and_primitive():
    prim = Primitive('UTB', 1, 0.4, 0.25, 0.75, 20.0)
    for bad in (-0.1, float('nan'), float('inf'), 'a'):
        with pytest.raises(InvalidParameter, match='t'):
            propagate([0, 0, 0, 0], PAPER, prim, bad)
    with pytest.raises(InvalidParameter, match='t must be >= 0'):
        propagate([0, 0, 0, 0], PAPER, prim, np.array([0.1, -1.0]))
    with pytest.raises(InvalidParameter, match='1-D'):
        propagate([0, 0, 0, 0], PAPER, prim, np.zeros((2, 2)))
    with pytest.raises(InvalidParameter, match='segments'):
        propagate([0, 0, 0, 0], PAPER, object(), 0.1)
    with pytest.raises(InvalidParameter, match='too long'):
        propagate([0.1, 0.0, 0, 0], PAPER, prim, 1000.0)
