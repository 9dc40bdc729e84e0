"""Tests of hip_reflex.planning.primitives: the bang-bang-bang torque profile."""

from hip_reflex import InvalidParameter, Primitive
from hip_reflex.planning.primitives import mean_torque
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def test_switch_times_and_segments():
    prim = Primitive('STB', -1, 0.8, 0.25, 0.75, 20.0)
    assert prim.switch_times() == pytest.approx((0.2, 0.6, 0.8), rel=1e-15)
    (d1, tau1), (d2, tau2), (d3, tau3) = prim.segments()
    assert (tau1, tau2, tau3) == (-20.0, 20.0, -20.0)
    assert d1 + d2 + d3 == pytest.approx(0.8, rel=1e-15)
    assert prim.is_posture_restoring
    assert not Primitive('PRATT', 1, 0.3, 1.0, 1.0, 20.0).is_posture_restoring


def test_torque_scalar_profile_and_zero_outside():
    prim = Primitive('UTB', 1, 1.0, 0.2, 0.7, 15.0)
    assert prim.torque(-1e-9) == 0.0
    assert prim.torque(0.0) == 15.0
    assert prim.torque(0.1999) == 15.0
    assert prim.torque(0.2) == -15.0
    assert prim.torque(0.6999) == -15.0
    assert prim.torque(0.7) == 15.0
    assert prim.torque(0.9999) == 15.0
    assert prim.torque(1.0) == 0.0
    assert prim.torque(7.0) == 0.0
    assert isinstance(prim.torque(0.5), float)


@settings(max_examples=50, deadline=None)
@given(sign=st.sampled_from([1, -1]), T=st.just(0.0) | st.floats(1e-3, 3), a=st.floats(0, 1),
       db=st.floats(0, 1))
def test_torque_array_matches_scalar_and_is_bounded(sign, T, a, db):
    prim = Primitive('UTB', sign, T, a, a + (1 - a) * db, 20.0)
    times = np.linspace(-0.5, T + 0.5, 97).reshape(97, 1)
    arr = prim.torque(times)
    assert arr.shape == times.shape
    assert np.all(np.abs(arr) <= 20.0)
    assert np.all(arr[(times < 0) | (times >= T)] == 0.0)
    for t, value in zip(times.ravel(), arr.ravel()):
        assert value == prim.torque(float(t))
    # The integral of the torque equals the sum of the segments'.
    expected = sum(d * tau for d, tau in prim.segments())
    fine = np.linspace(0.0, T, 200001)
    if T > 0:
        assert np.trapezoid(prim.torque(fine), fine) == pytest.approx(expected, abs=20 * T * 1e-4)


@pytest.mark.parametrize('kwargs, name', [
    ({'kind': 'XYZ'}, 'kind'), ({'sign': 0}, 'sign'), ({'sign': True}, 'sign'),
    ({'T': -1.0}, 'T'), ({'T': float('nan')}, 'T'), ({'a': 0.8}, 'a='),
    ({'b': 1.5}, 'b='), ({'a': float('inf')}, 'a'), ({'tau_max': 0.0}, 'tau_max'),
])
def test_bad_fields_raise_naming_them(kwargs, name):
    fields = {'kind': 'UTB', 'sign': 1, 'T': 0.5, 'a': 0.25, 'b': 0.75, 'tau_max': 20.0}
    fields.update(kwargs)
    with pytest.raises(InvalidParameter, match=name):
        Primitive(**fields)


def test_torque_rejects_non_finite_time():
    prim = Primitive('UTB', 1, 1.0, 0.2, 0.7, 15.0)
    with pytest.raises(InvalidParameter, match='t'):
        prim.torque(float('nan'))
    with pytest.raises(InvalidParameter, match='finite'):
        prim.torque(np.array([0.1, np.inf]))


def test_mean_torque_is_exact_over_any_interval():
    prim = Primitive('UTB', 1, 1.0, 0.2, 0.7, 10.0)
    assert mean_torque(prim, 0.0, 0.1) == 10.0
    assert mean_torque(prim, 0.15, 0.25) == pytest.approx(0.5 * 10 - 0.5 * 10)
    assert mean_torque(prim, 0.0, 1.0) == pytest.approx(10 * (0.2 - 0.5 + 0.3))
    assert mean_torque(prim, 0.95, 1.05) == pytest.approx(5.0)
    assert mean_torque(prim, 2.0, 3.0) == 0.0
