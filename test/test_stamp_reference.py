"""Tests of ``stamp_reference`` (the receiver's ``now`` for the future check)."""

from hip_reflex.estimation.estimator import Estimator, EstimatorConfig, ImuSample, JointSample
from hip_reflex.estimation.stamp_reference import StampReference, STREAM_TOLERANCE
from hip_reflex.model.leg_kinematics import standing_pose
from hip_reflex.model.robot_model import RobotModel
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest


def test_no_reference_before_the_first_sample_or_without_a_clock():
    ref = StampReference()
    assert ref.now(10.0) is None
    ref.accepted(5.0, None)  # accepted while the clock was not valid: still no reference
    assert ref.now(10.0) is None
    ref.accepted(5.0, 100.0)
    assert ref.now(None) is None


@given(st.floats(-1e9, 1e9), st.floats(0.0, 1e9), st.floats(0.0, 1e3))
def test_now_is_the_last_stamp_advanced_by_the_clock_whatever_the_offset(stamp, clock, elapsed):
    ref = StampReference()
    ref.accepted(stamp, clock)
    assert ref.now(clock + elapsed) == pytest.approx(stamp + elapsed, abs=1e-6 * (1 + abs(
        clock) + abs(stamp)))


def test_a_clock_that_goes_back_does_not_move_now_back():
    ref = StampReference()
    ref.accepted(5.0, 100.0)
    assert ref.now(90.0) == 5.0


def test_resync_after_consecutive_future_rejections():
    ref = StampReference(resync_after=3)
    ref.accepted(1.0, 0.0)
    for _ in range(2):
        ref.rejected('future_stamp')
        assert ref.now(0.1) == pytest.approx(1.1)
    ref.rejected('non_finite')  # other reasons neither count nor break the run
    ref.rejected('future_stamp')
    assert ref.now(0.1) is None  # the third in a row: the next sample is taken unchecked
    ref.accepted(5000.0, 0.1)
    assert ref.resyncs == 1
    assert ref.now(0.2) == pytest.approx(5000.1)


def test_an_accepted_sample_ends_a_run_of_future_rejections():
    ref = StampReference(resync_after=2)
    ref.accepted(1.0, 0.0)
    ref.rejected('future_stamp')
    ref.accepted(1.001, 0.001)
    ref.rejected('future_stamp')
    assert ref.now(0.002) is not None and ref.resyncs == 0


def test_consecutive_stale_rejections_ask_for_an_estimator_reset():
    ref = StampReference(resync_after=3)
    ref.accepted(100.0, 0.0)
    assert [ref.rejected('stale_stamp') for _ in range(3)] == [False, False, True]
    assert ref.resyncs == 1 and ref.now(1.0) is None  # reset: no reference


@pytest.mark.parametrize('bad', [0, -1, 1.5, True, '5'])
def test_bad_resync_after_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match='resync_after'):
        StampReference(resync_after=bad)


def _samples(model, stamp):
    q_hip, q_knee = standing_pose(model)
    names = model.joint_names
    joints = JointSample(stamp, names, (q_hip, q_knee, q_hip, q_knee), (0.0,) * 4)
    imu = ImuSample(stamp, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    return joints, imu


@settings(max_examples=30, deadline=None)
@given(st.floats(-1e8, 1e8), st.floats(STREAM_TOLERANCE * 1.01, 1e9))
def test_with_the_estimator_a_far_future_stamp_is_rejected_and_the_stream_goes_on(
        offset, jump):
    """Independent of the clock offset: the good stream is never locked out."""
    model = RobotModel()
    est = Estimator(model, EstimatorConfig(future_tolerance=STREAM_TOLERANCE))
    ref = StampReference()
    clock = 1000.0  # [s] receiver's clock; the robot's stamps are clock + offset
    for k in range(20):
        clock += 0.001
        stamp = clock + offset + (jump if k == 10 else 0.0)
        joints, _ = _samples(model, stamp)
        accepted = est.update_joints(joints, now=ref.now(clock))
        if accepted:
            ref.accepted(stamp, clock)
        else:
            ref.rejected(est.last_rejection)
        assert accepted == (k != 10), (k, est.rejection_counts())
    assert est.rejection_counts()['future_stamp'] == 1


def test_estimator_last_rejection():
    model = RobotModel()
    est = Estimator(model)
    assert est.last_rejection is None
    joints, imu = _samples(model, 2.0)
    assert est.update_joints(joints) and est.last_rejection is None
    old, _ = _samples(model, 1.0)
    assert not est.update_joints(old)
    assert est.last_rejection == 'stale_stamp'
    assert not est.update_imu(ImuSample(3.0, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    assert est.last_rejection == 'bad_quaternion'
    assert est.update_imu(imu) and est.last_rejection is None
