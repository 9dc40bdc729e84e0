"""Tests of identification: least squares on synthetic LIPFM data with known values."""

import math

from hip_reflex.estimation.identification import IdentificationError, identify_lipfm
from hip_reflex.model.lipfm import _advance, LipfmParams
import numpy as np
import pytest

TRUE = LipfmParams(mass=22.5, com_height=0.42, inertia=1.7, tau_max=20.0)


def simulate(params, seconds=6.0, dt=0.001, delay_steps=4, x_off=0.002, seed=0):
    """Exact LIPFM (closed form per step) under a delayed multi-sine plus a stabilising law."""
    rng = np.random.default_rng(seed)
    freqs = np.array([0.5, 1.3, 2.9, 4.1])
    phases = rng.uniform(0.0, 2.0 * math.pi, freqs.size)
    n = int(round(seconds / dt))
    s = (x_off, 0.0, 0.0, 0.0)
    gain = (-1500.0, -300.0, -30.0, -25.0)
    log = np.empty((n, 6))
    commanded = [0.0] * (delay_steps + 1)
    for k in range(n):
        t = k * dt
        u = float(np.sum(2.0 * np.sin(2.0 * math.pi * freqs * t + phases)))
        tau = -(gain[0] * (s[0] - x_off) + gain[1] * s[1] + gain[2] * s[2]
                + gain[3] * s[3]) + u
        commanded.append(tau)
        applied = commanded[-1 - delay_steps]
        log[k] = (t, *s, tau)
        # The model with an offset: x_ddot = omega^2 (x - x_off) - tau / (m z0).
        rel = (s[0] - x_off, s[1], s[2], s[3])
        rel = _advance(rel, params, applied, dt)
        s = (rel[0] + x_off, rel[1], rel[2], rel[3])
    return log


def test_identifies_the_known_model_delay_and_offset():
    data = simulate(TRUE)
    ident = identify_lipfm(*data.T)
    # 4 steps of transport delay plus half a step: the central-difference
    # acceleration at sample k averages the steps before and after it.
    assert ident.delay in (pytest.approx(0.004), pytest.approx(0.005))
    assert ident.omega == pytest.approx(TRUE.omega, rel=2e-3)
    assert ident.torque_gain == pytest.approx(1.0 / (TRUE.mass * TRUE.com_height), rel=2e-3)
    assert ident.inertia == pytest.approx(TRUE.inertia, rel=2e-3)
    assert ident.com_height == pytest.approx(TRUE.com_height, rel=4e-3)
    assert ident.mass == pytest.approx(TRUE.mass, rel=4e-3)
    assert ident.com_offset == pytest.approx(0.002, abs=1e-4)
    # What is left is the half-sample misalignment of the delay grid (about 1 %).
    assert ident.relative_residual_x < 0.02 and ident.relative_residual_theta < 0.02
    params = ident.lipfm_params(tau_max=20.0)
    assert params.omega == pytest.approx(ident.omega, rel=1e-9)


def test_wrong_delay_fits_worse():
    data = simulate(TRUE)
    right = identify_lipfm(*data.T, delays=[0.004])
    wrong = identify_lipfm(*data.T, delays=[0.0])
    assert wrong.relative_residual_theta > 5.0 * right.relative_residual_theta


def test_bad_input_is_rejected_with_a_reason():
    data = simulate(TRUE, seconds=1.0)
    t, x, x_dot, theta, theta_dot, tau = data.T
    with pytest.raises(IdentificationError, match='at least 200'):
        identify_lipfm(t[:50], x[:50], x_dot[:50], theta[:50], theta_dot[:50], tau[:50])
    with pytest.raises(IdentificationError, match='tau has 999 samples'):
        identify_lipfm(t, x, x_dot, theta, theta_dot, tau[:-1])
    bad = t.copy()
    bad[500:] += 0.01
    with pytest.raises(IdentificationError, match='uniform'):
        identify_lipfm(bad, x, x_dot, theta, theta_dot, tau)
    with pytest.raises(IdentificationError, match='non-finite'):
        identify_lipfm(t, x, x_dot, theta, theta_dot, np.where(t > 0.5, np.nan, tau))
    with pytest.raises(IdentificationError, match='does not excite'):
        identify_lipfm(t, x, x_dot, theta, theta_dot, np.zeros_like(tau))
    assert issubclass(IdentificationError, ValueError)
