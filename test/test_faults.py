"""
Tests of hip_reflex.eval.faults and faulty_plant: the fault injector of the robustness Monte Carlo.

Closed-form checks: the CoM height error puts the true CoM at ``z0 c`` where
the nominal estimator reads ``z0``; the pitch rotation adds exactly its angle
to the estimator's pitch; the delay line returns the readings of ``d`` ticks
earlier, stamped then; a lost joint sample holds the last command (ideal
actuators report the applied torque); the drop rate is binomial.  Without
faults the wrapper is the bare plant.
"""

from dataclasses import replace
import math

from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.faults import (draw_faults, FaultConfig, FaultConfigError, FaultDraw,
                                    NO_FAULTS, PAYLOAD_FAULTS, simulated_config)
from hip_reflex.eval.faulty_plant import _pitch_rotate, FaultyPlant, FaultySensors
from hip_reflex.model.robot_model import RobotModel
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.stats import binom
from sim_bridge.config import SimConfig

pytestmark = pytest.mark.sim
MODEL = RobotModel()


def estimate(obs):
    """Return the nominal estimator's state from one observation."""
    est = Estimator(MODEL)
    j, imu = obs.joints, obs.imu
    assert est.update_joints(JointSample(obs.time, j.names, j.position, j.velocity))
    assert est.update_imu(ImuSample(obs.time, imu.orientation_xyzw, imu.angular_velocity_body,
                                    imu.linear_acceleration_body))
    return est.state


@pytest.mark.parametrize('scale', [0.8, 0.9, 1.0, 1.13, 1.2])
@pytest.mark.parametrize('mass', [0.8, 1.2])
def test_com_height_error_true_height_where_the_estimator_reads_z0(scale, mass):
    draw = FaultDraw(com_height_scale=scale, mass_scale=mass)
    cfg = simulated_config(draw)
    s = (MODEL.com_height * scale - MODEL.foot_radius) / (MODEL.com_height - MODEL.foot_radius)
    assert cfg.thigh_length == pytest.approx(0.25 * s) and cfg.shank_length == pytest.approx(
        0.25 * s)
    assert cfg.total_mass == pytest.approx(SimConfig().total_mass * mass)
    with FaultyPlant(NO_FAULTS, np.random.default_rng(0), draw=draw) as plant:
        obs = plant.reset()
        assert obs.truth.com_position_world[2] == pytest.approx(MODEL.com_height * scale,
                                                                abs=2e-4)
        state = estimate(obs)
        assert state.z == pytest.approx(MODEL.com_height, abs=2e-4)
        assert state.x == pytest.approx(0.0, abs=1e-6)


def test_stiffness_and_inertia_errors_reach_the_simulated_robot():
    draw = FaultDraw(inertia_scale=0.85, hip_stiffness_scale=0.7, knee_stiffness_scale=1.3)
    cfg = simulated_config(draw)
    base = SimConfig()
    assert cfg.trunk_pitch_inertia == pytest.approx(1.6 * 0.85)
    assert cfg.hip_actuator.stiffness == pytest.approx(base.hip_actuator.stiffness * 0.7)
    assert cfg.knee_actuator.stiffness == pytest.approx(base.knee_actuator.stiffness * 1.3)
    assert cfg.hip_actuator.kp == base.hip_actuator.kp  # only the spring changes


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.2, 1.2), st.floats(-0.2, 0.2))
def test_pitch_rotation_adds_its_angle_to_the_estimated_pitch(theta, delta):
    q = (0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta))
    x, y, z, w = _pitch_rotate(q, delta)
    assert math.hypot(math.hypot(x, y), math.hypot(z, w)) == pytest.approx(1.0)
    assert math.atan2(2.0 * (w * y - x * z), w * w + x * x - y * y - z * z) == pytest.approx(
        theta + delta, abs=1e-12)


def test_draws_are_seeded_and_within_their_ranges():
    cfg = FaultConfig()
    draws = [draw_faults(cfg, np.random.default_rng(seed)) for seed in range(300)]
    assert draw_faults(cfg, np.random.default_rng(5)) == draws[5]
    for d in draws:
        assert abs(d.pitch_bias) <= cfg.pitch_bias and max(map(abs, d.gyro_bias)) <= cfg.gyro_bias
        assert cfg.delay_ticks[0] <= d.delay_ticks <= cfg.delay_ticks[1]
        for name, half in (('mass_scale', 0.2), ('inertia_scale', 0.2),
                           ('com_height_scale', 0.2), ('hip_stiffness_scale', 0.3),
                           ('knee_stiffness_scale', 0.3)):
            assert abs(getattr(d, name) - 1.0) <= half
    assert {d.delay_ticks for d in draws} == set(range(cfg.delay_ticks[0],
                                                       cfg.delay_ticks[1] + 1))
    assert max(d.mass_scale for d in draws) > 1.18 and min(d.mass_scale for d in draws) < 0.82


def test_payload_draws_are_seeded_within_their_ranges_and_reach_the_robot():
    draws = [draw_faults(PAYLOAD_FAULTS, np.random.default_rng(seed)) for seed in range(300)]
    assert draw_faults(PAYLOAD_FAULTS, np.random.default_rng(9)) == draws[9]
    for name, lo, hi in (('trunk_mass_scale', 0.8, 1.3), ('trunk_com_x', -0.03, 0.03),
                         ('trunk_com_z', 0.0, 0.05)):
        values = [getattr(d, name) for d in draws]
        assert lo <= min(values) < lo + 0.02 * (hi - lo)
        assert hi - 0.02 * (hi - lo) < max(values) <= hi
    # Without a payload the draw is the one of before (the payload is drawn last).
    plain = draw_faults(FaultConfig(), np.random.default_rng(9))
    assert replace(draws[9], trunk_mass_scale=1.0, trunk_com_x=0.0, trunk_com_z=0.0) == plain
    assert (plain.trunk_mass_scale, plain.trunk_com_x, plain.trunk_com_z) == (1.0, 0.0, 0.0)
    draw = replace(draws[9], mass_scale=1.1)
    sim = simulated_config(draw)
    assert sim.trunk_mass == pytest.approx(20.0 * 1.1 * draw.trunk_mass_scale)
    assert sim.thigh_mass == pytest.approx(0.45 * 1.1)
    assert sim.trunk_com_offset_x == draw.trunk_com_x
    assert sim.trunk_com_offset_z == draw.trunk_com_z


@pytest.mark.parametrize('field, value, text', [
    ('drop_probability', 1.5, 'drop_probability'), ('gyro_noise', -1.0, 'gyro_noise'),
    ('mass_error', math.nan, 'mass_error'), ('delay_ticks', (3, 1), 'delay_ticks'),
    ('stiffness_error', 0.9, 'stiffness_error'), ('payload_mass', (0.3, -0.2), 'payload_mass'),
    ('payload_mass', (math.nan, 0.1), 'payload_mass'), ('payload_com_x', 0.1, 'payload_com_x'),
    ('payload_com_z', 0.05, 'payload_com_z'), ('payload_com_z', (0.0, 0.3), 'payload_com_z')])
def test_fault_config_refuses_bad_values_naming_them(field, value, text):
    with pytest.raises(FaultConfigError, match=text):
        FaultConfig(**{field: value})
    with pytest.raises(ValueError, match='Generator'):
        draw_faults(FaultConfig(), 7)


def test_delay_line_returns_the_readings_of_d_ticks_before_stamped_then():
    d = 3
    cfg = replace(NO_FAULTS, delay_ticks=(d, d))
    draw = FaultDraw(delay_ticks=d)
    with FaultyPlant(cfg, np.random.default_rng(1), draw=draw) as faulty, \
            FaultyPlant(NO_FAULTS, np.random.default_rng(1), draw=FaultDraw()) as bare:
        assert faulty.delay == pytest.approx(d * 0.001)
        rest = bare.reset()
        first = faulty.reset(x_dot=0.1)
        assert first.time == pytest.approx(-d * 0.001)
        assert np.array_equal(first.joints.position, rest.joints.position)  # before the push
        truth = [bare.reset(x_dot=0.1)]
        delivered = [first]
        u = bare.standing_efforts
        for _ in range(10):
            truth.append(bare.step(u))
            delivered.append(faulty.step(u))
        for k in range(d, 11):
            assert delivered[k].time == pytest.approx(truth[k - d].time)
            assert np.array_equal(delivered[k].joints.position, truth[k - d].joints.position)
            assert np.array_equal(delivered[k].imu.angular_velocity_body,
                                  truth[k - d].imu.angular_velocity_body)
            assert np.array_equal(delivered[k].truth.com_velocity_world,
                                  truth[k].truth.com_velocity_world)  # the truth is current


def test_a_lost_joint_sample_holds_the_last_command_and_drops_are_binomial():
    ideal = replace(NO_FAULTS, drop_probability=0.3)
    base = SimConfig(actuator_mode='ideal')
    with FaultyPlant(ideal, np.random.default_rng(4), draw=FaultDraw(), base=base) as plant:
        obs = plant.reset()
        n, held = 400, 0
        last_applied = plant.standing_efforts
        for k in range(n):
            command = plant.standing_efforts + np.array([0.01 * (k % 7), 0.0, 0.0, 0.0])
            hold = plant._hold
            obs = plant.step(command)
            applied = plant.plant.observe().joints.effort  # ideal: the applied torque
            expected = last_applied if hold else command
            assert np.allclose(applied, expected), k
            last_applied = expected
            held += hold
        assert held == plant.sensors.dropped_joints - plant._hold
    # Joint drops ~ Binomial(n, p); IMU drops ~ Binomial(n - joint drops, p): within 99.9 %.
    sensors = FaultySensors(ideal, FaultDraw(), np.random.default_rng(9))
    with FaultyPlant(NO_FAULTS, np.random.default_rng(0), draw=FaultDraw()) as bare:
        obs = bare.reset()
        sensors.start(obs, 0.001)
        m = 2000
        for _ in range(m):
            sensors.deliver(obs)
    lo, hi = binom.ppf([0.0005, 0.9995], m - 1, 0.3)
    assert lo <= sensors.dropped_joints <= hi
    lo, hi = binom.ppf([0.0005, 0.9995], m - 1 - sensors.dropped_joints, 0.3)
    assert lo <= sensors.dropped_imu <= hi


def test_without_faults_the_wrapper_is_the_bare_plant():
    from sim_bridge.plant import BipedPlant
    config = controller_config('closed_loop')
    scenario = Push(dx_dot=0.1)
    with BipedPlant() as bare:
        a = run_episode(config, scenario, duration=0.6, plant=bare)
    with FaultyPlant(NO_FAULTS, np.random.default_rng(0)) as faulty:
        b = run_episode(config, scenario, duration=0.6, plant=faulty)
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.truth, b.truth)
    assert a.events == b.events == 1
