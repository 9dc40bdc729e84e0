"""BipedPlant: standing reset, whole-robot CoM, IMU, input validation, pushes."""

import math

import numpy as np
import pytest

from sim_bridge import kinematics
from sim_bridge.config import SimConfig
from sim_bridge.plant import BipedPlant, PlantInputError

pytestmark = pytest.mark.sim


@pytest.fixture(scope='module')
def plant():
    with BipedPlant() as p:
        yield p


def _hand_com(cfg, obs_q, theta):
    """Whole-robot CoM (x, z) by hand from link masses and the joint angles."""
    l1, l2 = cfg.thigh_length, cfg.shank_length
    m_t, m1, m2 = cfg.trunk_mass, cfg.thigh_mass, cfg.shank_mass
    hip = np.array(obs_q['hip'])
    num = m_t * hip
    for q_hip, q_knee in obs_q['legs']:
        p1 = theta + q_hip
        p2 = p1 + q_knee
        thigh_c = hip + 0.5 * l1 * np.array([-math.sin(p1), -math.cos(p1)])
        knee = hip + l1 * np.array([-math.sin(p1), -math.cos(p1)])
        shank_c = knee + 0.5 * l2 * np.array([-math.sin(p2), -math.cos(p2)])
        num = num + m1 * thigh_c + m2 * shank_c
    return num / (m_t + 2 * (m1 + m2))


def test_standing_reset_com_height_and_rest(plant):
    cfg = plant.config
    obs = plant.reset()
    com = obs.truth.com_position_world
    foot = obs.truth.foot_position_world
    assert com[2] == pytest.approx(cfg.com_height, abs=1e-4)
    assert com[0] - foot[0] == pytest.approx(0.0, abs=1e-6)
    assert foot[2] == pytest.approx(cfg.foot_radius, abs=1e-4)
    np.testing.assert_allclose(obs.truth.com_velocity_world, 0.0, atol=1e-12)
    assert obs.truth.trunk_pitch == 0.0 and obs.truth.trunk_pitch_rate == 0.0
    # Knee forward posture of docs/conventions.md.
    q = obs.joints.position
    assert q[0] < 0.0 and q[1] > 0.0 and q[2] < 0.0 and q[3] > 0.0
    assert obs.joints.names == ('left_hip', 'left_knee', 'right_hip', 'right_knee')
    assert not obs.truth.fallen


def test_com_matches_hand_computation(plant):
    obs = plant.reset(x=0.01, theta=0.3)
    q = obs.joints.position
    state = plant._p.getJointStates(plant.body_id, plant._planar,
                                    physicsClientId=plant.client_id)
    hip = (state[0][0], state[1][0])
    expect = _hand_com(plant.config, {'hip': hip, 'legs': [(q[0], q[1]), (q[2], q[3])]},
                       obs.truth.trunk_pitch)
    com = obs.truth.com_position_world
    np.testing.assert_allclose([com[0], com[2]], expect, atol=1e-9)
    assert com[0] - obs.truth.foot_position_world[0] == pytest.approx(0.01, abs=1e-6)
    assert com[2] == pytest.approx(plant.config.com_height, abs=1e-4)


def test_pitch_perturbation_counter_rotates_hips_feet_stay(plant):
    stand = plant.reset()
    tilted = plant.reset(theta=0.5)
    np.testing.assert_allclose(tilted.truth.foot_position_world,
                               stand.truth.foot_position_world, atol=1e-6)
    # The thigh's absolute angle barely changes: q_hip moves by about -theta.
    d_hip = tilted.joints.position[0] - stand.joints.position[0]
    assert d_hip == pytest.approx(-0.5, abs=0.05)


def test_imu_at_rest_reads_plus_g_up(plant):
    plant.reset()
    u = plant.standing_efforts
    for _ in range(20):
        obs = plant.step(u)
    acc = obs.imu.linear_acceleration_body
    assert acc[2] == pytest.approx(plant.config.gravity, rel=5e-3)
    assert abs(acc[0]) < 0.05
    np.testing.assert_allclose(obs.imu.orientation_xyzw, [0, 0, 0, 1], atol=1e-4)


@pytest.mark.parametrize('theta', [-0.6, 0.2, 0.75])
def test_imu_quaternion_matches_pitch(plant, theta):
    obs = plant.reset(theta=theta)
    expect = [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]
    np.testing.assert_allclose(obs.imu.orientation_xyzw, expect, atol=1e-6)
    # The trunk's z axis in world is (sin theta, 0, cos theta) (conventions.md).
    x, y, z, w = obs.imu.orientation_xyzw
    z_axis = [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)]
    np.testing.assert_allclose(z_axis, [math.sin(theta), 0, math.cos(theta)], atol=1e-6)


def test_reset_velocity_perturbation(plant):
    obs = plant.reset(x=0.004, x_dot=0.2, theta=0.1, theta_dot=0.5)
    np.testing.assert_allclose(obs.truth.lipfm_state, [0.004, 0.2, 0.1, 0.5], atol=1e-6)
    assert obs.truth.com_velocity_world[0] == pytest.approx(0.2, abs=1e-9)
    assert obs.truth.com_velocity_world[2] == pytest.approx(0.0, abs=1e-9)
    assert obs.truth.trunk_pitch_rate == pytest.approx(0.5, abs=1e-12)
    assert obs.imu.angular_velocity_body[1] == pytest.approx(0.5, abs=1e-12)


def test_impulse_changes_velocities_feet_stay(plant):
    plant.reset()
    u = plant.standing_efforts
    plant.step(u)
    before = plant.observe()
    plant.apply_impulse(delta_x_dot=0.2, delta_theta_dot=0.5)
    after = plant.observe()
    dv = after.truth.com_velocity_world - before.truth.com_velocity_world
    assert dv[0] == pytest.approx(0.2, abs=1e-6)
    assert dv[2] == pytest.approx(0.0, abs=1e-6)
    assert after.truth.trunk_pitch_rate - before.truth.trunk_pitch_rate == \
        pytest.approx(0.5, abs=1e-9)
    # Foot velocity stays zero: the foot position after a step barely moves.
    obs = plant.step(u)
    assert abs(obs.truth.foot_position_world[0] - before.truth.foot_position_world[0]) < 2e-4


def test_push_changes_momentum_like_the_impulse(plant):
    """A 0.1 s horizontal force F changes the CoM velocity by about F dt / m."""
    plant.reset()
    u = plant.standing_efforts
    force, dur = 40.0, 0.05
    plant.apply_push([force, 0.0, 0.0], [0.0, 0.0, 0.0], dur)
    v0 = plant.observe().truth.com_velocity_world[0]
    f_ground = 0.0
    for _ in range(50):
        obs = plant.step(u)
        f_ground += obs.truth.foot_contact_force_world[0] * plant.time_step
    dv = obs.truth.com_velocity_world[0] - v0
    m = plant.config.total_mass
    # Momentum balance with the measured ground reaction force (independent).
    assert dv == pytest.approx((force * dur + f_ground) / m, rel=0.02)
    assert dv > 0.5 * force * dur / m


def test_contact_force_at_rest_is_the_weight(plant):
    plant.reset()
    u = plant.standing_efforts
    for _ in range(10):
        obs = plant.step(u)
    f = obs.truth.foot_contact_force_world
    assert f[2] == pytest.approx(plant.config.total_mass * plant.config.gravity, rel=1e-3)
    assert abs(f[0]) < 1.0


def test_time_advances_and_reset_clears(plant):
    plant.reset()
    for _ in range(5):
        plant.step(np.zeros(4))
    assert plant.time == pytest.approx(5 * plant.time_step)
    assert plant.reset().time == 0.0


@pytest.mark.parametrize('bad, word', [
    ([0.0, 0.0, 0.0], 'shape'),
    ([0.0, float('nan'), 0.0, 0.0], 'left_knee'),
    ([0.0, 0.0, 0.0, float('inf')], 'right_knee'),
    ('abc', 'numeric'),
])
def test_step_rejects_bad_efforts(plant, bad, word):
    with pytest.raises(PlantInputError, match=word):
        plant.step(bad)


@pytest.mark.parametrize('kwargs, word', [
    ({'x': float('nan')}, 'x'),
    ({'theta_dot': float('inf')}, 'theta_dot'),
    ({'theta': 2.0}, 'theta'),
    ({'x': 0.6}, 'x=0.6'),
])
def test_reset_rejects_bad_values(plant, kwargs, word):
    with pytest.raises(ValueError, match=word):
        plant.reset(**kwargs)


@pytest.mark.parametrize('args, word', [
    (([1.0, 0.0], [0.0, 0.0, 0.0], 0.1), 'force_world'),
    (([1.0, 0.0, 0.0], [0.0, float('nan'), 0.0], 0.1), r'torque_world\[1\]'),
    (([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], -0.1), 'duration'),
    (([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], float('nan')), 'duration'),
])
def test_push_rejects_bad_values(plant, args, word):
    with pytest.raises(PlantInputError, match=word):
        plant.apply_push(*args)


def test_impulse_rejects_non_finite(plant):
    with pytest.raises(PlantInputError, match='delta_theta_dot'):
        plant.apply_impulse(0.0, float('nan'))


def test_two_plants_in_one_process_are_independent():
    with BipedPlant(SimConfig(actuator_mode='ideal')) as a, BipedPlant() as b:
        assert a.client_id != b.client_id
        a.reset(x_dot=0.3)
        b.reset()
        for _ in range(20):
            oa = a.step(a.standing_efforts)
            ob = b.step(b.standing_efforts)
        assert oa.truth.com_velocity_world[0] > 0.25
        assert abs(ob.truth.com_velocity_world[0]) < 0.01


def test_kinematics_solver_agrees_with_pybullet(plant):
    """The reset posture solver (planar model) and PyBullet's link states agree."""
    obs = plant.reset(x=-0.02, theta=-0.4)
    q = kinematics.solve_posture(plant.config, x=-0.02, theta=-0.4)
    np.testing.assert_allclose(obs.joints.position, q[3:], atol=1e-12)
    com = kinematics.com_position(plant.config, q)
    assert obs.truth.com_position_world[0] == pytest.approx(com[0], abs=1e-9)


def test_trunk_inertia_comes_from_the_urdf(plant):
    info = plant._p.getDynamicsInfo(plant.body_id, plant._trunk_link,
                                    physicsClientId=plant.client_id)
    assert info[0] == pytest.approx(plant.config.trunk_mass)
    assert info[2][1] == pytest.approx(plant.config.trunk_pitch_inertia)


def test_pure_torque_push_spins_the_trunk_by_tau_dt_over_j():
    """With zero hip torque the trunk (CoM at the hip) obeys theta_ddot = tau_ext / J."""
    with BipedPlant(SimConfig(actuator_mode='ideal')) as p:
        p.reset()
        u = p.standing_efforts
        p.apply_push([0.0, 0.0, 0.0], [0.0, 16.0, 0.0], 0.05)
        for _ in range(50):
            obs = p.step(u)
        assert obs.truth.trunk_pitch_rate == pytest.approx(16.0 * 0.05 / 1.6, rel=1e-3)
        assert obs.truth.trunk_pitch == pytest.approx(0.5 * 10.0 * 0.05 ** 2, rel=0.03)


def test_accelerometer_in_the_tilted_trunk_frame():
    """Standing still with the trunk pitched: f_body = R^T (0, 0, g) = g (-sin, 0, cos)."""
    with BipedPlant(SimConfig(actuator_mode='ideal')) as p:
        theta = 0.5
        p.reset(theta=theta)
        for _ in range(30):
            obs = p.step(p.standing_efforts)
        th = obs.truth.trunk_pitch
        assert th == pytest.approx(theta, abs=1e-3)
        g = p.config.gravity
        np.testing.assert_allclose(obs.imu.linear_acceleration_body,
                                   [-g * math.sin(th), 0.0, g * math.cos(th)], atol=0.1)


def test_friction_bounds_the_horizontal_ground_force():
    """
    A shove on a slippery floor makes the feet slide; |F_x| never exceeds mu F_z.

    With free hips the legs pass little horizontal force (about 0.03-0.05 F_z
    for this shove), so mu is lowered to 0.02 to reach the friction limit
    (pyramid friction is exact for planar motion).
    """
    with BipedPlant(SimConfig(actuator_mode='ideal', ground_friction=0.02)) as p:
        p.reset()
        u = p.standing_efforts
        p.apply_push([600.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.03)
        ratios = []
        foot0 = p.observe().truth.foot_position_world[0]
        for _ in range(30):
            obs = p.step(u)
            f = obs.truth.foot_contact_force_world
            if f[2] > 10.0:
                ratios.append(abs(f[0]) / f[2])
        mu = p.config.ground_friction
        assert max(ratios) <= mu + 1e-6
        assert max(ratios) > 0.95 * mu  # it did saturate (sliding)
        assert abs(obs.truth.foot_position_world[0] - foot0) > 1e-3  # slid


def test_fallen_is_latched_until_reset():
    with BipedPlant(SimConfig(actuator_mode='ideal')) as p:
        p.reset(theta=1.3, theta_dot=3.0)
        for _ in range(200):
            obs = p.step([0.0, 0.0, 0.0, 0.0])
            if obs.truth.fallen:
                break
        assert obs.truth.fallen
        for _ in range(5):
            assert p.step([0.0, 0.0, 0.0, 0.0]).truth.fallen
        assert not p.reset().truth.fallen


def test_episodes_are_deterministic_and_reset_leaves_no_state():
    """Same commands from the same reset: identical trajectories, fresh or reused plant."""
    def run(p):
        p.reset(x_dot=0.1)
        u = p.standing_efforts
        out = []
        for i in range(150):
            obs = p.step(u + np.array([1.0, 0.0, 1.0, 0.0]) * math.sin(0.02 * i))
            out.append(np.concatenate([obs.truth.com_position_world, obs.joints.effort,
                                       obs.imu.linear_acceleration_body]))
        return np.array(out)

    with BipedPlant() as a, BipedPlant() as b:
        first = run(a)
        np.testing.assert_array_equal(run(a), first)
        np.testing.assert_array_equal(run(b), first)
        # A different episode in between (here a fall) must leave nothing
        # behind either: contact caches, actuator or push state.
        a.reset(theta=0.4, theta_dot=1.0)
        a.apply_push([30.0, 0.0, 0.0], [0.0, 5.0, 0.0], 0.05)
        for _ in range(400):
            a.step(np.zeros(4))
        np.testing.assert_array_equal(run(a), first)


def test_reset_after_a_fall_is_standing_again(plant):
    # A reset must not read the contacts of the last (fallen) step: found by
    # the closed-loop runner, whose episodes after a fall started 'fallen'.
    plant.reset(x_dot=0.3)
    for _ in range(3000):
        if plant.step(np.zeros(4)).truth.fallen:
            break
    assert plant.observe().truth.fallen, 'the robot should fall without hip torque'
    obs = plant.reset()
    assert not obs.truth.fallen
    assert not plant.step(plant.standing_efforts).truth.fallen


def test_runaway_reason_names_what_ran_away():
    from sim_bridge.plant import GroundTruth, runaway_reason

    def truth(position=(0.0, 0.0, 0.4), velocity=(0.0, 0.0, 0.0), pitch=0.0, rate=0.0):
        return GroundTruth(np.array(position, dtype=float), np.array(velocity, dtype=float),
                           np.zeros(3), pitch, rate, np.zeros(3), False)
    assert runaway_reason(truth()) == ''
    assert runaway_reason(truth(velocity=(2.0, 0.0, -1.0), pitch=1.5)) == ''  # a fall
    assert runaway_reason(truth(velocity=(6.0, 0.0, 9.0))) == \
        'CoM speed 10.8 m/s > 10 m/s'
    assert runaway_reason(truth(position=(0.0, 0.0, 42.0))) == 'CoM height 42 m > 2 m'
    assert runaway_reason(truth(rate=math.nan)).startswith('non-finite state')
    assert runaway_reason(truth(position=(math.inf, 0.0, 0.4))).startswith('non-finite')


@pytest.mark.parametrize('offset_x, offset_z', [(0.03, 0.0), (-0.03, 0.05), (0.0, 0.05)])
def test_trunk_com_offset_moves_the_whole_body_com(plant, offset_x, offset_z):
    """A payload offset moves PyBullet's CoM by m_t / m R_y(theta) (cx, cz) at the same joints."""
    cfg = plant.config.with_changes(trunk_com_offset_x=offset_x, trunk_com_offset_z=offset_z)
    theta = 0.2
    nominal = plant.reset(theta=theta)
    base = [st[0] for st in plant._p.getJointStates(plant.body_id, plant._planar
                                                    + plant._actuated,
                                                    physicsClientId=plant.client_id)]
    with BipedPlant(cfg) as loaded:
        loaded.reset()
        loaded._set_state(np.array(base), np.zeros(7))
        obs = loaded._sensors.read(0.0)
    shift = cfg.trunk_mass / cfg.total_mass * np.array(
        [offset_x * math.cos(theta) + offset_z * math.sin(theta),
         -offset_x * math.sin(theta) + offset_z * math.cos(theta)])
    com, com0 = obs.truth.com_position_world, nominal.truth.com_position_world
    np.testing.assert_allclose([com[0] - com0[0], com[2] - com0[2]], shift, atol=1e-9)
    assert np.linalg.norm(shift) > 0.005  # the offset moves it by millimetres
    np.testing.assert_allclose([com[0], com[2]], kinematics.com_position(cfg, np.array(base)),
                               atol=1e-9)


def test_reset_with_a_trunk_com_offset_stands_over_the_feet():
    """The reset posture puts the true CoM (payload included) over the feet at z0."""
    cfg = SimConfig(trunk_com_offset_x=0.03, trunk_com_offset_z=0.05)
    with BipedPlant(cfg) as loaded:
        obs = loaded.reset(x=0.004)
        com, foot = obs.truth.com_position_world, obs.truth.foot_position_world
        assert com[0] - foot[0] == pytest.approx(0.004, abs=1e-6)
        assert com[2] == pytest.approx(cfg.com_height, abs=1e-4)
        info = loaded._p.getDynamicsInfo(loaded.body_id, loaded._trunk_link,
                                         physicsClientId=loaded.client_id)
        np.testing.assert_allclose(info[3], (0.03, 0.0, 0.05), atol=1e-12)
