"""Tests of hip_reflex.model.virtual_leg: statics, torque realisation, signs, limits."""

import math

from hip_reflex.model import leg_kinematics as lk
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import ground_force, HeightGains, joint_efforts, trunk_torque
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

MODEL = RobotModel()


def potential_energy(model, phi_shank, q_knee, q_hip):
    """
    Potential energy with the foot pinned at the origin, foot-rooted coordinates.

    Coordinates: absolute shank angle, knee and hip angles; trunk pitch
    theta = phi_shank - q_knee - q_hip.  Summed over the bodies independently
    of the module under test.
    """
    phi_thigh = phi_shank - q_knee
    knee_z = model.shank_length * math.cos(phi_shank)
    hip_z = knee_z + model.thigh_length * math.cos(phi_thigh)
    n = model.leg_count
    return model.gravity * (model.trunk_mass * hip_z
                            + n * model.thigh_mass * 0.5 * (knee_z + hip_z)
                            + n * model.shank_mass * 0.5 * knee_z)


def static_torques(model, theta, q_hip, q_knee):
    """Generalised gravity forces (ankle, knee, hip) = dV/dq by central differences."""
    q = np.array([theta + q_hip + q_knee, q_knee, q_hip])
    h = 1e-6
    grad = []
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        grad.append((potential_energy(model, *(q + dq))
                     - potential_energy(model, *(q - dq))) / (2 * h))
    return grad


@pytest.mark.parametrize('pitch', [0.0, 0.2, -0.5])
@pytest.mark.parametrize('model', [MODEL, RobotModel(thigh_mass=2.0, shank_mass=1.0)])
def test_rest_at_z0_holds_gravity_exactly(model, pitch):
    q_hip, q_knee = lk.standing_pose(model, model.com_height, pitch)
    x, z_foot = lk.com_position(model, pitch, q_hip, q_knee)
    z = lk.com_height_above_ground(model, z_foot)
    efforts = joint_efforts(model, 0.0, pitch, q_hip, q_knee, x, z, 0.0)
    ankle, knee, hip = static_torques(model, pitch, q_hip, q_knee)
    assert ankle == pytest.approx(0.0, abs=1e-6)  # CoM over the foot: static pose
    n = model.leg_count
    assert efforts[1] * n == pytest.approx(knee, rel=1e-6)
    assert efforts[3] == efforts[1]
    assert efforts[0] * n == pytest.approx(hip, abs=1e-6)
    assert efforts[0] == pytest.approx(0.0, abs=1e-12)
    # Knee forward under load: the knee effort extends the knee (negative).
    assert efforts[1] < 0.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-20.0, 20.0), st.floats(-0.5, 0.5), st.floats(0.3, 0.45),
       st.floats(-0.05, 0.05))
def test_massless_legs_match_full_chain_jacobian_transpose(tau, pitch, height, z_dot):
    """With (nearly) massless legs, efforts = J^T W of the foot-rooted chain with tau_a = 0."""
    model = RobotModel(thigh_mass=1e-9, shank_mass=1e-9, knee_torque_limit=1e6)
    q_hip, q_knee = lk.standing_pose(model, height, pitch)
    x, z_foot = lk.com_position(model, pitch, q_hip, q_knee)
    z = z_foot + model.foot_radius
    efforts = joint_efforts(model, tau, pitch, q_hip, q_knee, x, z, z_dot)
    f_x, f_z = ground_force(model, tau, x, z, z_dot)

    # Forward map of the foot-rooted chain: (phi_shank, q_knee, q_hip) -> (x, z, theta)
    # of the hip relative to the contact point (z above the ground); the foot
    # sphere rolls without slipping, so its centre moves by r * phi_shank.
    def forward(q):
        phi2, qk, qh = q
        phi1 = phi2 - qk
        return np.array([model.foot_radius * phi2 + model.shank_length * math.sin(phi2)
                         + model.thigh_length * math.sin(phi1),
                         model.foot_radius + model.shank_length * math.cos(phi2)
                         + model.thigh_length * math.cos(phi1),
                         phi1 - qh])
    q = np.array([pitch + q_hip + q_knee, q_knee, q_hip])
    jac = np.zeros((3, 3))
    h = 1e-7
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        jac[:, j] = (forward(q + dq) - forward(q - dq)) / (2 * h)
    generalized = jac.T @ np.array([f_x, f_z, tau])  # (ankle, knee, hip) in URDF sense
    assert generalized[0] == pytest.approx(0.0, abs=1e-5)
    assert 2 * efforts[1] == pytest.approx(generalized[1], abs=1e-5)
    assert 2 * efforts[0] == pytest.approx(generalized[2], abs=1e-6)  # FD error ~1e-9


@settings(max_examples=200, deadline=None)
@given(st.floats(-20.0, 20.0))
def test_efforts_realise_trunk_torque(tau):
    q_hip, q_knee = lk.standing_pose(MODEL)
    efforts = joint_efforts(MODEL, tau, 0.0, q_hip, q_knee, 0.0, MODEL.com_height, 0.0)
    assert trunk_torque(MODEL, efforts) == pytest.approx(tau, abs=1e-12)
    assert efforts[0] == efforts[2] == pytest.approx(-tau / 2)


def test_hip_sign_convention():
    q_hip, q_knee = lk.standing_pose(MODEL)
    efforts = joint_efforts(MODEL, 5.0, 0.0, q_hip, q_knee, 0.0, 0.4, 0.0)
    assert efforts[0] == pytest.approx(-2.5)  # tau = -(u_lh + u_rh)


def test_eq2_horizontal_force():
    f_x, f_z = ground_force(MODEL, 4.0, 0.01, 0.4, 0.0)
    assert f_z == pytest.approx(MODEL.total_mass * MODEL.gravity)
    assert f_x == pytest.approx((0.01 * f_z - 4.0) / 0.4)


def test_height_feedback_signs():
    q_hip, q_knee = lk.standing_pose(MODEL)
    nominal = joint_efforts(MODEL, 0.0, 0.0, q_hip, q_knee, 0.0, 0.4, 0.0)[1]
    low = joint_efforts(MODEL, 0.0, 0.0, q_hip, q_knee, 0.0, 0.39, 0.0)[1]
    high = joint_efforts(MODEL, 0.0, 0.0, q_hip, q_knee, 0.0, 0.41, 0.0)[1]
    falling = joint_efforts(MODEL, 0.0, 0.0, q_hip, q_knee, 0.0, 0.4, -0.1)[1]
    assert low < nominal < high  # too low: extend harder (more negative knee effort)
    assert falling < nominal
    gains = HeightGains(100.0, 0.0)
    f_z = ground_force(MODEL, 0.0, 0.0, 0.39, 0.0, gains=gains)[1]
    assert f_z == pytest.approx(MODEL.total_mass * (MODEL.gravity + 100.0 * 0.01))


def test_ground_force_never_pulls():
    assert ground_force(MODEL, 0.0, 0.0, 0.5, 10.0)[1] == 0.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e6, 1e6), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0),
       st.floats(-1.0, 1.0), st.floats(1e-6, 2.0), st.floats(-100.0, 100.0))
def test_efforts_always_within_limits(tau, theta, q_hip, q_knee, x, z, z_dot):
    efforts = joint_efforts(MODEL, tau, theta, q_hip, q_knee, x, z, z_dot)
    assert all(math.isfinite(e) for e in efforts)
    assert abs(efforts[0]) <= MODEL.hip_joint_limit and abs(efforts[2]) <= MODEL.hip_joint_limit
    assert abs(efforts[1]) <= MODEL.knee_torque_limit
    assert abs(efforts[3]) <= MODEL.knee_torque_limit


@pytest.mark.parametrize('name, index', [
    ('tau', 1), ('theta', 2), ('q_hip', 3), ('q_knee', 4), ('x', 5), ('z', 6), ('z_dot', 7)])
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_raise_naming_the_input(name, index, bad):
    args = [MODEL, 0.0, 0.0, -0.6, 1.2, 0.0, 0.4, 0.0]
    args[index] = bad
    with pytest.raises(ValueError, match=name):
        joint_efforts(*args)


@pytest.mark.parametrize('z', [0.0, -0.1])
def test_non_positive_height_raises(z):
    with pytest.raises(ValueError, match='z must be > 0'):
        joint_efforts(MODEL, 0.0, 0.0, -0.6, 1.2, 0.0, z, 0.0)


def test_bad_gains_rejected():
    with pytest.raises(ValueError, match='stiffness'):
        HeightGains(stiffness=-1.0)
    with pytest.raises(ValueError, match='damping'):
        HeightGains(damping=math.nan)
