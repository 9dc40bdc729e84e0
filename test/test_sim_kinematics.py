"""Planar kinematics used by reset / impulse: posture and velocity solves (hypothesis)."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from sim_bridge import kinematics
from sim_bridge.config import SimConfig

CFG = SimConfig()


def numeric_jacobian(fun, q, eps=1e-6):
    """Return the central-difference Jacobian of ``fun`` at ``q``."""
    cols = []
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = eps
        cols.append((fun(q + dq) - fun(q - dq)) / (2 * eps))
    return np.stack(cols, axis=1)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-0.05, 0.05), theta=st.floats(-1.2, 1.2), foot_x=st.floats(-1.0, 1.0))
def test_posture_meets_its_constraints(x, theta, foot_x):
    q = kinematics.solve_posture(CFG, x=x, theta=theta, foot_x=foot_x)
    for leg in (0, 1):
        foot = kinematics.leg_points(CFG, q, leg)['foot']
        np.testing.assert_allclose(foot, [foot_x, CFG.foot_radius], atol=1e-9)
    com = kinematics.com_position(CFG, q)
    np.testing.assert_allclose(com, [foot_x + x, CFG.com_height], atol=1e-9)
    assert q[2] == theta
    assert q[4] > 0.0  # knee forward
    knee = kinematics.leg_points(CFG, q, 0)['knee']
    hip = kinematics.leg_points(CFG, q, 0)['hip']
    # The knee lies in front of the hip-foot line (conventions.md).
    foot = np.array([foot_x, CFG.foot_radius])
    along = (knee[1] - hip[1]) / (foot[1] - hip[1])
    line_x = hip[0] + along * (foot[0] - hip[0])
    assert knee[0] > line_x


@settings(max_examples=30, deadline=None)
@given(x=st.floats(-0.05, 0.05), theta=st.floats(-1.0, 1.0),
       hip=st.floats(-0.3, 0.3), knee=st.floats(-0.3, 0.3))
def test_jacobians_match_finite_differences(x, theta, hip, knee):
    q = kinematics.solve_posture(CFG, x=x, theta=theta)
    loaded = CFG.with_changes(trunk_com_offset_x=0.03, trunk_com_offset_z=0.05)
    np.testing.assert_allclose(
        kinematics.com_jacobian(loaded, q),
        numeric_jacobian(lambda v: kinematics.com_position(loaded, v), q), atol=1e-8)
    q = q + np.array([0.0, 0.0, 0.0, hip, knee, -hip, 0.5 * knee])
    jc = kinematics.com_jacobian(CFG, q)
    np.testing.assert_allclose(jc, numeric_jacobian(lambda v: kinematics.com_position(CFG, v), q),
                               atol=1e-8)
    for leg in (0, 1):
        jf = kinematics.foot_jacobian(CFG, q, leg)
        num = numeric_jacobian(lambda v: kinematics.leg_points(CFG, v, leg)['foot'], q)
        np.testing.assert_allclose(jf, num, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(xd=st.floats(-0.5, 0.5), thd=st.floats(-2.0, 2.0), theta=st.floats(-1.0, 1.0))
def test_velocity_solve_keeps_feet_at_rest(xd, thd, theta):
    q = kinematics.solve_posture(CFG, theta=theta)
    v = kinematics.solve_velocity(CFG, q, np.array([xd, 0.0]), thd)
    np.testing.assert_allclose(kinematics.com_jacobian(CFG, q) @ v, [xd, 0.0], atol=1e-10)
    for leg in (0, 1):
        np.testing.assert_allclose(kinematics.foot_jacobian(CFG, q, leg) @ v, 0.0, atol=1e-10)
    assert v[2] == pytest.approx(thd)


def test_static_torques_balance_gravity_by_virtual_work():
    """At the standing posture the static torques do no net virtual work with gravity."""
    q = kinematics.solve_posture(CFG)
    fz = 0.5 * CFG.total_mass * CFG.gravity
    u = kinematics.static_joint_torques(CFG, q, np.array([0.0, fz]))
    # Hips carry nothing when the CoM is over the feet.
    assert abs(u[0]) < 1e-9 and abs(u[2]) < 1e-9
    # Knee: moment of the ground force and the shank weight about the knee.
    pts = kinematics.leg_points(CFG, q, 0)
    r_foot = pts['foot'] - pts['knee']
    r_shank = pts['shank_com'] - pts['knee']
    expect = -(-r_foot[0] * fz) - r_shank[0] * CFG.shank_mass * CFG.gravity
    assert u[1] == pytest.approx(expect, rel=1e-12)
    assert u[1] == pytest.approx(u[3])
    assert u[1] < 0.0  # the knee pushes against collapsing (knee forward)


def test_unreachable_posture_raises_by_name():
    with pytest.raises(kinematics.KinematicsError, match='x=0.6'):
        kinematics.solve_posture(CFG, x=0.6)
    with pytest.raises(kinematics.KinematicsError, match='theta'):
        kinematics.solve_posture(CFG, theta=math.nan)


def test_posture_found_where_fsolve_reports_slow_progress():
    # fsolve stops with ier 5 ("not making good progress") here, at a residual of 1e-17.
    q = kinematics.solve_posture(CFG, x=0.006748578299078725, theta=0.0, foot_x=0.0)
    np.testing.assert_allclose(kinematics.com_position(CFG, q),
                               [0.006748578299078725, CFG.com_height], atol=1e-9)
