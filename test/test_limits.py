"""Tests of limits and the solver's pitch and friction limits."""

from hip_reflex import (friction_peak, LipfmParams, pitch_peak, Primitive, propagate,
                        solve_primitive, UnrecoverableDisturbance)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

PAPER = LipfmParams(mass=10.0, com_height=0.4, inertia=0.8, tau_max=20.0, gravity=9.8)


def sampled_peaks(state, prim, n=4001):
    """
    Dense-sample peaks: |theta| and |F_x|/(m g) with F_x = (m g x - tau)/z0 (Eq. 2).

    Also returns the sampling tolerances: the largest change of each quantity
    between neighbouring samples (its rate times the sample spacing).

    """
    t = np.linspace(0.0, prim.T, n)
    tau = prim.torque(t)
    # At t = T the torque is already zero; use the last segment's torque there.
    tau[-1] = prim.torque(prim.T * (1 - 1e-15)) if prim.T > 0 else 0.0
    # Both ends of every segment, with that segment's torque (a segment may
    # be shorter than the sample spacing).
    start = 0.0
    ends_t, ends_tau = [], []
    for duration, seg_tau in prim.segments():
        if duration > 0.0:
            ends_t += [start, start + duration]
            ends_tau += [seg_tau, seg_tau]
        start += duration
    t = np.concatenate([t, ends_t])
    tau = np.concatenate([tau, ends_tau])
    states = propagate(state, PAPER, prim, t)
    fx = (PAPER.mass * PAPER.gravity * states[:, 0] - tau) / PAPER.com_height
    dt = prim.T / (n - 1)
    tol_pitch = np.abs(states[:, 3]).max() * dt + 1e-12
    tol_fx = np.abs(states[:, 1]).max() * dt / PAPER.com_height + 1e-12
    return (np.abs(states[:, 2]).max(), np.abs(fx).max() / (PAPER.mass * PAPER.gravity),
            tol_pitch, tol_fx)


@settings(max_examples=30, deadline=None)
@given(x=st.floats(-0.03, 0.03), xd=st.floats(-0.4, 0.4), th=st.floats(-0.4, 0.4),
       thd=st.floats(-2, 2), sign=st.sampled_from([1, -1]), T=st.floats(0.05, 1.2),
       a=st.floats(0, 1), db=st.floats(0, 1))
def test_analytic_peaks_match_dense_sampling(x, xd, th, thd, sign, T, a, db):
    prim = Primitive('UTB', sign, T, a, a + (1 - a) * db, 20.0)
    state = [x, xd, th, thd]
    pitch, friction, tol_pitch, tol_fx = sampled_peaks(state, prim)
    exact_pitch = pitch_peak(state, PAPER, prim)
    exact_friction = friction_peak(state, PAPER, prim)
    # The analytic peak bounds every sample and is attained to sampling accuracy.
    assert exact_pitch >= pitch - 1e-12
    assert exact_pitch <= pitch + tol_pitch
    assert exact_friction >= friction - 1e-12
    assert exact_friction <= friction + tol_fx


def test_pitch_limit_rejects_or_accepts():
    state = [0.0, 0.0, 0.2, 1.0]
    prim = solve_primitive(state, PAPER)
    peak = pitch_peak(state, PAPER, prim)
    assert peak > 0.2  # the trunk first tilts further
    assert solve_primitive(state, PAPER, theta_max=peak * 1.01) == prim
    with pytest.raises(UnrecoverableDisturbance, match='theta_max') as err:
        solve_primitive(state, PAPER, theta_max=peak * 0.99)
    assert err.value.reason == 'pitch_limit'
    assert err.value.value == pytest.approx(peak) and err.value.amount > 0


def test_friction_limit_rejects_or_accepts():
    state = [0.0, 0.3, 0.0, 0.0]
    prim = solve_primitive(state, PAPER)
    peak = friction_peak(state, PAPER, prim)
    # |F_x| reaches at least tau_max / (m g z0) at t = 0 (x = 0, tau = +-tau_max).
    assert peak >= PAPER.tau_max / (PAPER.mass * PAPER.gravity * PAPER.com_height) - 1e-12
    assert solve_primitive(state, PAPER, mu=peak * 1.01) == prim
    with pytest.raises(UnrecoverableDisturbance, match='mu') as err:
        solve_primitive(state, PAPER, mu=peak * 0.99)
    assert err.value.reason == 'friction_limit' and err.value.limit == pytest.approx(peak * .99)


def test_empty_primitive_peaks_are_initial_values():
    prim = Primitive('UTB', 1, 0.0, 0.25, 0.75, 20.0)
    assert pitch_peak([0.01, 0.0, -0.3, 0.0], PAPER, prim) == 0.3
    assert friction_peak([0.01, 0.0, -0.3, 0.0], PAPER, prim) == pytest.approx(0.01 / 0.4)
