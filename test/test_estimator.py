"""Tests of estimator: the estimate, pitch extraction, and rejection of bad samples."""

import math

from hip_reflex.estimation.estimator import (EstimatedState, Estimator, EstimatorConfig, ImuSample,
                                             JointSample, REJECT_REASONS)
from hip_reflex.estimation.imu_frame import mounting_quaternion
from hip_reflex.model import leg_kinematics as lk
from hip_reflex.model.robot_model import RobotModel
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

MODEL = RobotModel()
NAMES = ('left_hip', 'left_knee', 'right_hip', 'right_knee')


def pitch_quaternion(theta, roll=0.0, yaw=0.0):
    """Trunk-to-world quaternion (x, y, z, w) of R = Rz(yaw) Ry(theta) Rx(roll)."""
    return tuple(Rotation.from_euler('ZYX', [yaw, theta, roll]).as_quat())


def joints(stamp=1.0, q_hip=-0.6, q_knee=1.2, qd_hip=0.0, qd_knee=0.0):
    return JointSample(stamp, NAMES, (q_hip, q_knee, q_hip, q_knee),
                       (qd_hip, qd_knee, qd_hip, qd_knee), (0.0, 0.0, 0.0, 0.0))


def imu(stamp=1.0, theta=0.0, theta_dot=0.0):
    return ImuSample(stamp, pitch_quaternion(theta), (0.0, theta_dot, 0.0), (0.0, 0.0, 9.81))


def ready_estimator(**kwargs):
    est = Estimator(MODEL, **kwargs)
    assert est.update_joints(joints())
    assert est.state is None  # no IMU yet
    assert est.update_imu(imu())
    assert est.state is not None
    return est


def test_estimate_matches_kinematics():
    est = Estimator(MODEL)
    q_hip, q_knee = lk.standing_pose(MODEL, 0.4, 0.1)
    assert est.update_imu(ImuSample(2.0, pitch_quaternion(0.1), (0.3, 0.5, -0.2),
                                    (0.0, 0.0, 9.81)))
    assert est.update_joints(joints(2.001, q_hip, q_knee, 0.4, -0.7))
    state = est.state
    com = lk.com_state(MODEL, 0.1, 0.5, q_hip, q_knee, 0.4, -0.7, rolling_foot=True)
    assert state.theta == pytest.approx(0.1, abs=1e-12)
    assert state.theta_dot == 0.5
    assert state.x == pytest.approx(0.0, abs=1e-12)
    assert state.z == pytest.approx(0.4, abs=1e-12)
    assert state.x_dot == pytest.approx(com.x_dot, abs=1e-12)
    assert state.z_dot == pytest.approx(com.z_dot, abs=1e-12)
    assert (state.q_hip, state.q_knee) == pytest.approx((q_hip, q_knee))
    assert (state.stamp, state.joint_stamp, state.imu_stamp) == (2.001, 2.001, 2.0)
    assert state.oldest_stamp == 2.0


def test_rolling_foot_option():
    q_hip, q_knee = lk.standing_pose(MODEL)
    rates = (0.5, 0.4, -0.7)  # theta_dot, qd_hip, qd_knee
    values = {}
    for rolling in (True, False):
        est = Estimator(MODEL, EstimatorConfig(rolling_foot=rolling))
        assert est.update_imu(ImuSample(0.0, pitch_quaternion(0.0), (0.0, rates[0], 0.0)))
        assert est.update_joints(JointSample(0.0, NAMES, (q_hip, q_knee, q_hip, q_knee),
                                             (rates[1], rates[2], rates[1], rates[2])))
        values[rolling] = est.state.x_dot
    assert values[True] - values[False] == pytest.approx(MODEL.foot_radius * sum(rates))


def test_lipfm_state():
    pytest.importorskip('hip_reflex.model.lipfm')
    state = ready_estimator().state
    assert state.lipfm_state().as_tuple() == (state.x, state.x_dot, state.theta,
                                              state.theta_dot)


@settings(max_examples=300, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi),
       st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_pitch_and_rate_exact_for_any_heading_and_roll(theta, roll, yaw, yaw_rate,
                                                       pitch_rate, roll_rate):
    """A real IMU's heading is arbitrary: the pitch and its rate must not depend on it."""
    quat = pitch_quaternion(theta, roll, yaw)
    # Body rates of the ZYX angle rates (independent kinematics, scipy's rotation above).
    omega = (roll_rate - yaw_rate * math.sin(theta),
             pitch_rate * math.cos(roll) + yaw_rate * math.cos(theta) * math.sin(roll),
             -pitch_rate * math.sin(roll) + yaw_rate * math.cos(theta) * math.cos(roll))
    est = Estimator(MODEL)
    assert est.update_imu(ImuSample(0.0, quat, omega))
    assert est.update_joints(joints(0.0))
    assert math.remainder(est.state.theta - theta, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    if abs(math.cos(theta)) > 1e-6:
        assert est.state.theta_dot == pytest.approx(pitch_rate, abs=1e-6)


def test_pitch_at_a_heading_of_90_degrees_is_the_pitch():
    # The yaw-only formula atan2(-R20, R00) reads 90 degrees here.
    est = Estimator(MODEL)
    assert est.update_imu(ImuSample(0.0, pitch_quaternion(0.1, 0.0, math.pi / 2),
                                    (0.0, 0.3, 0.0)))
    assert est.update_joints(joints(0.0))
    assert est.state.theta == pytest.approx(0.1, abs=1e-12)
    assert est.state.theta_dot == pytest.approx(0.3, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.2, 1.2), st.floats(-math.pi, math.pi), st.floats(-0.6, 0.6),
       st.floats(-0.6, 0.6), st.floats(-math.pi, math.pi), st.floats(-2.0, 2.0))
def test_a_mounted_imu_gives_the_trunk_pitch_and_rate(theta, yaw, m_roll, m_pitch, m_yaw,
                                                      pitch_rate):
    """The IMU frame rotated in the trunk (``imu.mounting_rpy``): the trunk's angles come out."""
    mounting = mounting_quaternion(m_roll, m_pitch, m_yaw)
    mount = Rotation.from_euler('ZYX', [m_yaw, m_pitch, m_roll])
    if mounting is None:  # no rotation
        assert (m_roll, m_pitch, m_yaw) == (0.0, 0.0, 0.0)
    else:
        assert mounting == pytest.approx(tuple(mount.as_quat()), abs=1e-12)
    trunk = Rotation.from_euler('ZYX', [yaw, theta, 0.0])
    q_imu = tuple((trunk * mount).as_quat())
    omega_imu = tuple(mount.inv().apply([0.0, pitch_rate, 0.0]))
    est = Estimator(MODEL, EstimatorConfig(imu_mounting=mounting))
    assert est.update_imu(ImuSample(0.0, q_imu, omega_imu))
    assert est.update_joints(joints(0.0))
    assert est.state.theta == pytest.approx(theta, abs=1e-9)
    assert est.state.theta_dot == pytest.approx(pitch_rate, abs=1e-9)
    # Read as if unmounted, the same sample gives another pitch: the parameter matters.
    plain = Estimator(MODEL)
    assert plain.update_imu(ImuSample(0.0, q_imu, omega_imu))
    assert plain.update_joints(joints(0.0))
    if abs(m_pitch) > 0.05 and abs(m_roll) < 0.01 and abs(m_yaw) < 0.01:
        assert abs(plain.state.theta - theta) > 0.04


def test_an_imu_sample_in_another_frame_is_rejected_and_counted():
    est = Estimator(MODEL, EstimatorConfig(imu_frame_id='imu_link'))
    assert not est.update_imu(ImuSample(0.0, pitch_quaternion(0.0), (0.0, 0.0, 0.0),
                                        frame_id='base_link'))
    assert est.last_rejection == 'wrong_frame'
    assert est.rejection_counts()['wrong_frame'] == 1
    assert est.update_imu(ImuSample(0.0, pitch_quaternion(0.0), (0.0, 0.0, 0.0),
                                    frame_id='imu_link'))
    # Not checked: no expected frame, or a sample without one.
    assert Estimator(MODEL).update_imu(ImuSample(0.0, pitch_quaternion(0.0), (0.0, 0.0, 0.0),
                                                 frame_id='anything'))


@pytest.mark.parametrize('bad', [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0),
                                 (0.0, 0.0, float('nan'), 1.0)])
def test_the_mounting_must_be_a_unit_quaternion(bad):
    with pytest.raises(ValueError, match='imu_mounting'):
        EstimatorConfig(imu_mounting=bad)


@pytest.mark.parametrize('theta', [1.5, -1.5, 1.7, 2.5, -3.0])
def test_pitch_where_naive_euler_fails(theta):
    """An unnormalised quaternion (within tolerance) or |pitch| > pi/2 breaks asin(2(wy - xz))."""
    est = Estimator(MODEL)
    assert est.update_joints(joints(0.0))
    quat = tuple(1.004 * c for c in pitch_quaternion(theta))
    assert est.update_imu(ImuSample(0.0, quat, (0.0, 0.0, 0.0)))
    assert est.state.theta == pytest.approx(theta, abs=1e-12)
    x, y, z, w = quat
    naive = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - x * z))))
    assert abs(naive - theta) > 0.05


def test_pitch_exact_with_pure_roll():
    est = Estimator(MODEL)
    assert est.update_imu(ImuSample(0.0, pitch_quaternion(1.45, roll=0.3), (0.0, 0.0, 0.0)))
    assert est.update_joints(joints(0.0))
    assert est.state.theta == pytest.approx(1.45, abs=1e-12)


def test_sign_of_pitch_follows_conventions():
    # Trunk z axis in world is (sin theta, 0, cos theta): a quaternion about +y.
    est = Estimator(MODEL)
    half = 0.25
    assert est.update_imu(ImuSample(0.0, (0.0, math.sin(half), 0.0, math.cos(half)),
                                    (0.0, 0.0, 0.0)))
    assert est.update_joints(joints(0.0))
    assert est.state.theta == pytest.approx(0.5)


def test_non_unit_quaternion_within_tolerance_is_normalised():
    est = Estimator(MODEL)
    quat = tuple(1.005 * c for c in pitch_quaternion(0.3))
    assert est.update_imu(ImuSample(0.0, quat, (0.0, 0.0, 0.0)))
    assert est.update_joints(joints(0.0))
    assert est.state.theta == pytest.approx(0.3, abs=1e-12)


def test_joint_order_and_extra_joints_do_not_matter():
    est = ready_estimator()
    reference = est.state
    sample = JointSample(1.0, ('arm', 'right_knee', 'left_hip', 'neck', 'right_hip', 'left_knee'),
                         (9.0, 1.2, -0.6, math.nan, -0.6, 1.2),
                         (9.0, 0.0, 0.0, math.inf, 0.0, 0.0), ())
    assert est.update_joints(sample)
    assert est.state == reference


def test_legs_are_averaged():
    est = ready_estimator()
    sample = JointSample(1.0, NAMES, (-0.5, 1.0, -0.7, 1.4), (0.2, 0.0, 0.4, 1.0))
    assert est.update_joints(sample)
    expected = lk.com_state(MODEL, 0.0, 0.0, -0.6, 1.2, 0.3, 0.5, rolling_foot=True)
    assert est.state.q_hip == pytest.approx(-0.6) and est.state.q_knee == pytest.approx(1.2)
    assert est.state.x_dot == pytest.approx(expected.x_dot)


def bad_joint_samples():
    good = joints(2.0)
    return [
        ('non_finite', JointSample(2.0, NAMES, (math.nan, 1.2, -0.6, 1.2), good.velocity)),
        ('non_finite', JointSample(2.0, NAMES, good.position, (0.0, 0.0, math.inf, 0.0))),
        ('non_finite', JointSample(math.nan, NAMES, good.position, good.velocity)),
        ('missing_joint', JointSample(2.0, NAMES[:3], good.position[:3], good.velocity[:3])),
        ('duplicate_joint', JointSample(2.0, NAMES + ('left_hip',), good.position + (0.0,),
                                        good.velocity + (0.0,))),
        ('length_mismatch', JointSample(2.0, NAMES, good.position[:3], good.velocity)),
        ('length_mismatch', JointSample(2.0, NAMES, good.position, ())),
        ('length_mismatch', JointSample(2.0, NAMES, good.position, good.velocity, (1.0,))),
        ('malformed', JointSample(2.0, NAMES, ('a', 1.2, -0.6, 1.2), good.velocity)),
        ('malformed', JointSample(2.0, 'left_hip', good.position, good.velocity)),
        ('malformed', JointSample(None, NAMES, good.position, good.velocity)),
        ('malformed', JointSample(2.0, (1, 2, 3, 4), good.position, good.velocity)),
        ('out_of_range', JointSample(2.0, NAMES, (1e300, 1.2, -0.6, 1.2), good.velocity)),
        ('out_of_range', JointSample(2.0, NAMES, good.position, (1e9, 0.0, 0.0, 0.0))),
        ('stale_stamp', joints(0.5)),
    ]


def bad_imu_samples():
    quat = pitch_quaternion(0.2)
    return [
        ('non_finite', ImuSample(2.0, (math.nan, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))),
        ('non_finite', ImuSample(2.0, quat, (0.0, math.inf, 0.0))),
        ('non_finite', ImuSample(2.0, quat, (0.0, 0.0, 0.0), (math.nan, 0.0, 0.0))),
        ('non_finite', ImuSample(math.inf, quat, (0.0, 0.0, 0.0))),
        ('bad_quaternion', ImuSample(2.0, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))),
        ('bad_quaternion', ImuSample(2.0, (0.0, 0.0, 0.0, 1.5), (0.0, 0.0, 0.0))),
        ('bad_quaternion', ImuSample(2.0, (1e200, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))),
        ('length_mismatch', ImuSample(2.0, quat[:3], (0.0, 0.0, 0.0))),
        ('length_mismatch', ImuSample(2.0, quat, (0.0, 0.0))),
        ('malformed', ImuSample(2.0, quat, None)),
        ('malformed', ImuSample(2.0, 'quat', (0.0, 0.0, 0.0))),
        ('out_of_range', ImuSample(2.0, quat, (0.0, 1e6, 0.0))),
        ('stale_stamp', ImuSample(0.5, quat, (0.0, 0.0, 0.0))),
    ]


@pytest.mark.parametrize('reason, sample', bad_joint_samples())
def test_bad_joint_sample_rejected_counted_and_ignored(reason, sample):
    est = ready_estimator()
    before = est.state
    counts = est.rejection_counts()
    assert est.update_joints(sample) is False
    assert est.state is before
    after = est.rejection_counts()
    assert after[reason] == counts[reason] + 1
    assert sum(after.values()) == sum(counts.values()) + 1
    assert est.last_joint_stamp == 1.0


@pytest.mark.parametrize('reason, sample', bad_imu_samples())
def test_bad_imu_sample_rejected_counted_and_ignored(reason, sample):
    est = ready_estimator()
    before = est.state
    counts = est.rejection_counts()
    assert est.update_imu(sample) is False
    assert est.state is before
    after = est.rejection_counts()
    assert after[reason] == counts[reason] + 1
    assert sum(after.values()) == sum(counts.values()) + 1
    assert est.last_imu_stamp == 1.0


def test_equal_stamp_accepted_older_rejected():
    est = ready_estimator()
    assert est.update_joints(joints(1.0))
    assert not est.update_joints(joints(0.999))
    assert est.rejection_counts()['stale_stamp'] == 1


def test_future_stamp_only_with_now():
    est = ready_estimator(config=EstimatorConfig(future_tolerance=0.1))
    assert not est.update_joints(joints(5.0), now=1.0)
    assert est.rejection_counts()['future_stamp'] == 1
    assert not est.update_imu(imu(5.0), now=1.0)
    assert est.rejection_counts()['future_stamp'] == 2
    assert est.update_joints(joints(1.05), now=1.0)
    assert est.update_imu(imu(5.0))  # no clock given: a gap (e.g. after stale) is fine


def test_reset_after_clock_jump():
    est = ready_estimator()
    assert not est.update_joints(joints(0.0))
    est.reset()
    assert est.state is None
    assert est.update_joints(joints(0.0)) and est.update_imu(imu(0.0))
    assert est.rejection_counts()['stale_stamp'] == 1
    assert est.accepted_joints == 2 and est.accepted_imu == 2


def test_counters_expose_every_reason():
    assert set(Estimator(MODEL).rejection_counts()) == set(REJECT_REASONS)
    assert Estimator(MODEL).rejected == 0


def test_wrong_argument_types_raise():
    est = Estimator(MODEL)
    with pytest.raises(TypeError, match='JointSample'):
        est.update_joints(imu())
    with pytest.raises(TypeError, match='ImuSample'):
        est.update_imu(joints())
    with pytest.raises(TypeError, match='RobotModel'):
        Estimator('robot')


@pytest.mark.parametrize('field, value', [
    ('quaternion_tolerance', 0.0), ('max_abs_rate', math.inf), ('future_tolerance', -1.0),
    ('max_abs_position', math.nan), ('rolling_foot', 1)])
def test_config_validation(field, value):
    with pytest.raises(ValueError, match=field):
        EstimatorConfig(**{field: value})


# Hypothesis fuzz -------------------------------------------------------------------------

weird_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                        st.sampled_from([0.0, 1.0, -1.0, 1e300, -1e300, 5e-324]))
plain_float = st.floats(-3.0, 3.0)
value = st.one_of(plain_float, plain_float, weird_float, st.just('x'), st.none(), st.booleans())
name = st.sampled_from(NAMES + ('arm', 'neck', ''))
stamp = st.one_of(st.floats(0.0, 10.0), weird_float, st.none())


@st.composite
def joint_sample(draw):
    names = draw(st.lists(name, min_size=0, max_size=7))
    n = len(names)
    size = st.sampled_from([n, n, n, max(0, n - 1), n + 1])
    position = draw(st.lists(value, min_size=draw(size), max_size=n + 1))
    velocity = draw(st.lists(value, min_size=draw(size), max_size=n + 1))
    effort = draw(st.one_of(st.just([]), st.lists(value, max_size=n + 1)))
    return JointSample(draw(stamp), names, position, velocity, effort)


@st.composite
def imu_sample(draw):
    quat = draw(st.one_of(
        st.floats(-1.6, 1.6).map(pitch_quaternion),
        st.lists(value, min_size=3, max_size=5)))
    rates = draw(st.lists(value, min_size=2, max_size=4))
    accel = draw(st.lists(value, min_size=3, max_size=3))
    return ImuSample(draw(stamp), quat, rates, accel)


def check_estimate_finite(state):
    assert isinstance(state, EstimatedState)
    for field in ('stamp', 'x', 'x_dot', 'theta', 'theta_dot', 'z', 'z_dot', 'q_hip', 'q_knee'):
        assert math.isfinite(getattr(state, field)), field


@settings(max_examples=400, deadline=None)
@given(st.lists(st.one_of(joint_sample(), imu_sample()), min_size=1, max_size=25),
       st.one_of(st.none(), st.floats(0.0, 10.0)))
def test_fuzz_never_raises_and_rejections_never_change_the_estimate(samples, now):
    est = Estimator(MODEL)
    rng = np.random.default_rng(7)
    # Start from a valid estimate half of the time.
    if rng.random() < 0.5:
        est.update_joints(joints(0.0))
        est.update_imu(imu(0.0))
    for sample in samples:
        before = est.state
        counts = est.rejection_counts()
        if isinstance(sample, JointSample):
            accepted = est.update_joints(sample, now=now)
        else:
            accepted = est.update_imu(sample, now=now)
        after = est.rejection_counts()
        if accepted:
            assert after == counts
            if est.state is not None:
                check_estimate_finite(est.state)
        else:
            assert est.state is before
            assert sum(after.values()) == sum(counts.values()) + 1
