"""Tests of hip_reflex.model.leg_kinematics against independent computations."""

import math

from hip_reflex.model import leg_kinematics as lk
from hip_reflex.model.robot_model import RobotModel
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

MODEL = RobotModel()
angle = st.floats(-1.5, 1.5)
rate = st.floats(-10.0, 10.0)


def independent_com(model, theta, q_hip, q_knee):
    """Whole-robot CoM minus foot centre by summing the bodies, with numpy rotations."""
    def down(phi, length):
        # Rotation by phi about +y applied to (0, -length) in (x, z).
        rot = np.array([[math.cos(phi), math.sin(phi)], [-math.sin(phi), math.cos(phi)]])
        return rot @ np.array([0.0, -length])
    hip = np.zeros(2)
    knee = hip + down(theta + q_hip, model.thigh_length)
    foot = knee + down(theta + q_hip + q_knee, model.shank_length)
    bodies = [(model.trunk_mass, hip)]
    for _ in range(model.leg_count):
        bodies.append((model.thigh_mass, 0.5 * (hip + knee)))
        bodies.append((model.shank_mass, 0.5 * (knee + foot)))
    total = sum(m for m, _ in bodies)
    com = sum(m * p for m, p in bodies) / total
    return com - foot, knee, foot


@settings(max_examples=200, deadline=None)
@given(angle, angle, st.floats(0.0, 2.5))
def test_com_matches_body_sum(theta, q_hip, q_knee):
    rel, knee, foot = independent_com(MODEL, theta, q_hip, q_knee)
    x, z = lk.com_position(MODEL, theta, q_hip, q_knee)
    assert x == pytest.approx(rel[0], abs=1e-12)
    assert z == pytest.approx(rel[1], abs=1e-12)
    pts = lk.leg_points(MODEL, theta, q_hip, q_knee)
    assert (pts.knee_x, pts.knee_z) == pytest.approx(tuple(knee), abs=1e-12)
    assert (pts.foot_x, pts.foot_z) == pytest.approx(tuple(foot), abs=1e-12)


def test_convention_examples():
    # Straight leg hanging down from an upright trunk: foot 0.5 m below the hip.
    pts = lk.leg_points(MODEL, 0.0, 0.0, 0.0)
    assert pts.foot_x == pytest.approx(0.0) and pts.foot_z == pytest.approx(-0.5)
    # Positive hip angle swings the thigh backward (knee at -x).
    pts = lk.leg_points(MODEL, 0.0, 0.3, 0.0)
    assert pts.knee_x < 0.0
    # Trunk pitched forward with the leg fixed in the trunk: foot moves to -x,
    # so the CoM is ahead of the foot.
    x, _ = lk.com_position(MODEL, 0.2, 0.0, 0.0)
    assert x > 0.0


@settings(max_examples=200, deadline=None)
@given(angle, angle, st.floats(0.0, 2.5), rate, rate, rate)
def test_velocity_matches_finite_differences(theta, q_hip, q_knee, td, qdh, qdk):
    state = lk.com_state(MODEL, theta, td, q_hip, q_knee, qdh, qdk)
    h = 1e-6
    xp, zp = lk.com_position(MODEL, theta + h * td, q_hip + h * qdh, q_knee + h * qdk)
    xm, zm = lk.com_position(MODEL, theta - h * td, q_hip - h * qdh, q_knee - h * qdk)
    assert state.x_dot == pytest.approx((xp - xm) / (2 * h), abs=1e-6)
    assert state.z_dot == pytest.approx((zp - zm) / (2 * h), abs=1e-6)
    x, z = lk.com_position(MODEL, theta, q_hip, q_knee)
    assert (state.x, state.z) == pytest.approx((x, z), abs=1e-15)


@settings(max_examples=100, deadline=None)
@given(angle, angle, st.floats(0.0, 2.5), rate, rate, rate)
def test_rolling_foot_world_velocity(theta, q_hip, q_knee, td, qdh, qdk):
    """World CoM velocity when the foot sphere rolls: foot centre x = r * phi_shank + c."""
    state = lk.com_state(MODEL, theta, td, q_hip, q_knee, qdh, qdk, rolling_foot=True)
    h = 1e-6

    def com_world_x(eps):
        th, qh, qk = theta + eps * td, q_hip + eps * qdh, q_knee + eps * qdk
        rel, _, _ = independent_com(MODEL, th, qh, qk)
        return rel[0] + MODEL.foot_radius * (th + qh + qk)
    assert state.x_dot == pytest.approx((com_world_x(h) - com_world_x(-h)) / (2 * h), abs=1e-6)
    plain = lk.com_state(MODEL, theta, td, q_hip, q_knee, qdh, qdk)
    assert (state.x, state.z, state.z_dot) == (plain.x, plain.z, plain.z_dot)


@settings(max_examples=100, deadline=None)
@given(angle, angle, st.floats(0.0, 2.5))
def test_jacobian_matches_finite_differences(theta, q_hip, q_knee):
    jac = np.array(lk.com_jacobian(MODEL, theta, q_hip, q_knee))
    h = 1e-6
    q = np.array([theta, q_hip, q_knee])
    numeric = np.zeros((2, 3))
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        numeric[:, j] = (np.array(lk.com_position(MODEL, *(q + dq)))
                         - np.array(lk.com_position(MODEL, *(q - dq)))) / (2 * h)
    np.testing.assert_allclose(jac, numeric, atol=1e-7)


@pytest.mark.parametrize('pitch', [0.0, 0.3, -0.75, 1.2])
@pytest.mark.parametrize('height', [0.3, 0.4, 0.45])
def test_standing_pose_puts_com_over_foot(pitch, height):
    q_hip, q_knee = lk.standing_pose(MODEL, height, pitch)
    rel, _, _ = independent_com(MODEL, pitch, q_hip, q_knee)
    assert rel[0] == pytest.approx(0.0, abs=1e-12)
    assert lk.com_height_above_ground(MODEL, rel[1]) == pytest.approx(height, abs=1e-12)
    assert q_knee > 0.0  # knee forward
    assert q_hip + pitch < 0.0  # thigh leans back from the knee to the hip


def test_standing_pose_default_height_and_human_posture():
    q_hip, q_knee = lk.standing_pose(MODEL)
    assert q_hip < 0.0 < q_knee
    x, z = lk.com_position(MODEL, 0.0, q_hip, q_knee)
    assert x == pytest.approx(0.0, abs=1e-12)
    assert z + MODEL.foot_radius == pytest.approx(MODEL.com_height, abs=1e-12)


@pytest.mark.parametrize('height', [0.6, 0.52, 0.02, math.nan, math.inf])
def test_standing_pose_out_of_reach(height):
    with pytest.raises(ValueError, match='com_height'):
        lk.standing_pose(MODEL, height)


def test_effective_lengths_closed_form():
    big_l1, big_l2 = lk.effective_lengths(MODEL)
    assert big_l1 == pytest.approx(0.25 - 2 * (0.225 + 0.45) * 0.25 / 21.8)
    assert big_l2 == pytest.approx(0.25 - 2 * 0.225 * 0.25 / 21.8)


def test_vectorised_inputs_match_scalar_calls():
    rng = np.random.default_rng(11)
    theta, q_hip, q_knee, td, qdh, qdk = (rng.uniform(-1.0, 1.0, 50) for _ in range(6))
    pos = lk.com_position(MODEL, theta, q_hip, q_knee)
    state = lk.com_state(MODEL, theta, td, q_hip, q_knee, qdh, qdk, rolling_foot=True)
    pts = lk.leg_points(MODEL, theta, q_hip, q_knee)
    for i in range(50):
        scalar = lk.com_state(MODEL, float(theta[i]), float(td[i]), float(q_hip[i]),
                              float(q_knee[i]), float(qdh[i]), float(qdk[i]), rolling_foot=True)
        assert (pos[0][i], pos[1][i]) == pytest.approx((scalar.x, scalar.z), abs=1e-15)
        assert tuple(v[i] for v in state) == pytest.approx(tuple(scalar), abs=1e-15)
        one = lk.leg_points(MODEL, float(theta[i]), float(q_hip[i]), float(q_knee[i]))
        assert tuple(v[i] for v in pts) == pytest.approx(tuple(one), abs=1e-15)
    assert isinstance(lk.com_position(MODEL, 0.1, 0.2, 0.3)[0], float)
