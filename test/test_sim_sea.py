"""Series elastic actuator model: exact discretisation, bandwidth, limits, ideal mode."""

import numpy as np
import pytest
from scipy import signal

from sim_bridge.config import SeaParams, SimConfig
from sim_bridge.plant import BipedPlant
from sim_bridge.sea import (ActuatorBank, locked_step_response, measure_torque_bandwidth)

HIP = SimConfig().hip_actuator


def closed_loop_tf(p: SeaParams, with_damper: bool = False):
    """
    Return the continuous locked-joint transfer function from tau_ref.

    To ``k delta`` (the loop's feedback), or with ``with_damper`` to the
    transmitted torque ``k delta + d delta'``.
    """
    wn2 = (1.0 + p.kp) * p.stiffness / p.motor_inertia
    c1 = (p.damping + p.kd * p.stiffness) / p.motor_inertia
    num = [wn2 * p.damping / p.stiffness, wn2] if with_damper else [wn2]
    return signal.TransferFunction(num, [1.0, c1, wn2])


def test_small_step_matches_continuous_solution():
    """Unsaturated step: the exact ZOH integration equals the continuous ODE solution."""
    amp = 0.5  # [N m], small enough that the motor never saturates
    t, tau = locked_step_response(HIP, amp, duration=0.1)
    _, y = signal.step(closed_loop_tf(HIP), T=t)
    # Measured torque is k delta + d delta'; compare k delta via the TF plus
    # the damping term from the TF's derivative.
    tf = closed_loop_tf(HIP)
    deriv = signal.TransferFunction(np.polymul([HIP.damping / HIP.stiffness, 0.0], tf.num),
                                    tf.den)
    _, yd = signal.step(deriv, T=t)
    np.testing.assert_allclose(tau, amp * (y + yd), atol=1e-9)


def test_bandwidth_is_a_few_tens_of_hz_and_agrees_with_the_model():
    bw = measure_torque_bandwidth(HIP)
    assert 20.0 < bw.bandwidth_hz < 100.0
    w, mag = signal.freqresp(closed_loop_tf(HIP, with_damper=True),
                             w=np.linspace(1.0, 2000.0, 200000))
    f3 = w[np.argmax(np.abs(mag) < 1 / np.sqrt(2))] / (2 * np.pi)
    # Continuous model vs the sampled (1 kHz, ZOH) measurement: within 5 %.
    assert bw.bandwidth_hz == pytest.approx(f3, rel=0.05)
    # Step: reaches the command, rise time consistent with the bandwidth.
    assert bw.settling_error < 1e-3
    assert 0.2 < bw.rise_time_s * bw.bandwidth_hz < 0.6
    assert bw.overshoot < 0.2


def test_stiffer_loop_is_faster():
    slow = measure_torque_bandwidth(SeaParams(kp=2.0))
    fast = measure_torque_bandwidth(SeaParams(kp=15.0, kd=0.07))
    assert fast.bandwidth_hz > slow.bandwidth_hz
    assert fast.rise_time_s < slow.rise_time_s


def test_torque_command_is_clipped_and_motor_limited():
    bank = ActuatorBank([HIP], 0.001, 'sea')
    bank.reset([0.0], [0.0])
    zero = np.zeros(1)
    peak = 0.0
    for _ in range(400):
        bank.step(np.array([100.0]), zero, zero)
        peak = max(peak, abs(bank.last_motor_torque[0]))
    assert peak <= HIP.motor_torque_limit + 1e-12
    assert bank.measured_torque(zero, zero)[0] == pytest.approx(HIP.torque_limit, rel=1e-3)


def test_tracks_while_the_joint_moves():
    """The inner loop holds the spring torque while the link side moves at 2 rad/s."""
    bank = ActuatorBank([HIP], 0.001, 'sea')
    bank.reset([0.0], [0.0])
    v = np.array([2.0])
    for k in range(500):
        q = np.array([2.0 * k * 0.001])
        bank.step(np.array([4.0]), q, v)
    q = np.array([2.0 * 500 * 0.001])
    # Steady error of a PD loop against a ramp: small compared with the command.
    assert bank.measured_torque(q, v)[0] == pytest.approx(4.0, abs=0.2)


def test_exact_integration_is_stable_for_very_stiff_springs():
    stiff = SeaParams(stiffness=1e6, motor_inertia=1e-3, kp=1.0, kd=0.0)
    t, tau = locked_step_response(stiff, 1.0, duration=0.2)
    assert np.all(np.isfinite(tau))
    assert abs(tau[-1] - 1.0) < 1e-2


def test_ideal_mode_torque_equals_clipped_command():
    bank = ActuatorBank([HIP, HIP], 0.001, 'ideal')
    out = bank.step(np.array([3.0, -25.0]), np.zeros(2), np.zeros(2))
    np.testing.assert_array_equal(out, [3.0, -HIP.torque_limit])
    np.testing.assert_array_equal(bank.measured_torque(np.zeros(2), np.zeros(2)), out)


@pytest.mark.sim
def test_plant_ideal_effort_reading_equals_command():
    with BipedPlant(SimConfig(actuator_mode='ideal')) as plant:
        cmd = plant.standing_efforts + np.array([2.0, 0.5, -1.0, 0.5])
        obs = plant.step(cmd)
        np.testing.assert_array_equal(obs.joints.effort, cmd)
        big = plant.step([50.0, -70.0, -50.0, 70.0])
        np.testing.assert_array_equal(big.joints.effort, [10.0, -60.0, -10.0, 60.0])


@pytest.mark.sim
def test_plant_sea_effort_follows_command_with_lag():
    with BipedPlant(SimConfig(actuator_mode='sea')) as plant:
        base = plant.standing_efforts
        cmd = base + np.array([3.0, 0.0, 3.0, 0.0])
        first = plant.step(cmd).joints.effort
        for _ in range(60):
            obs = plant.step(cmd)
        assert abs(first[0]) < 2.5  # not there after one step
        assert obs.joints.effort[0] == pytest.approx(3.0, abs=0.15)


def test_bank_rejects_bad_mode_and_step():
    with pytest.raises(ValueError, match='bogus'):
        ActuatorBank([HIP], 0.001, 'bogus')
    with pytest.raises(ValueError, match='time_step'):
        ActuatorBank([HIP], 0.0, 'sea')


@pytest.mark.parametrize('field, value', [('stiffness', 0.0), ('kp', -1.0),
                                          ('motor_inertia', float('nan')),
                                          ('torque_limit', -3.0)])
def test_sea_params_validated(field, value):
    with pytest.raises(ValueError, match=field):
        SeaParams(**{field: value})
