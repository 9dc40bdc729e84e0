"""
Property-based fuzzing of the ROS-free estimator.

Each bad sample is a valid sample with exactly one defect, so the expected
rejection reason is known independently of the estimator: NaN and inf,
wrong array lengths, missing or duplicated joint names, zero or
non-normalised quaternions, stamps in the past or the far future, huge
values, wrong types.  Properties: the defect is rejected with its reason
(exactly one counter moves by one) and the estimate is untouched; harmless
oddities (extra joints with garbage, any joint order, no efforts, a
quaternion norm within tolerance) are accepted with the same estimate;
garbage interleaved into a good stream leaves exactly the estimate of the
good stream alone; bursts (equal stamps) and gaps are accepted, older
stamps are not.
"""

import math

from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample, REJECT_REASONS
from hip_reflex.model.robot_model import RobotModel
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

MODEL = RobotModel()
NAMES = MODEL.joint_names
QUAT_TOL = 0.01  # EstimatorConfig().quaternion_tolerance
FUTURE_TOL = 0.5  # EstimatorConfig().future_tolerance [s]
MAX_ANGLE, MAX_RATE = 100.0, 1000.0  # EstimatorConfig() maxima [rad], [rad/s]

NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
ANGLE = st.floats(-1.5, 1.5)
RATE = st.floats(-20.0, 20.0)


@st.composite
def good_joints(draw, stamp):
    """Draw a valid joint sample: our four joints in a random order."""
    q_hip, q_knee = draw(st.floats(-1.2, 0.0)), draw(st.floats(0.2, 2.0))
    qd_hip, qd_knee = draw(RATE), draw(RATE)
    values = {NAMES[0]: (q_hip, qd_hip), NAMES[1]: (q_knee, qd_knee),
              NAMES[2]: (q_hip, qd_hip), NAMES[3]: (q_knee, qd_knee)}
    order = draw(st.permutations(NAMES))
    names, position, velocity = list(order), [values[n][0] for n in order], \
        [values[n][1] for n in order]
    effort = [0.0] * 4 if draw(st.booleans()) else []
    return JointSample(stamp, tuple(names), tuple(position), tuple(velocity), tuple(effort))


def quaternion(theta):
    """Return the trunk-to-world (x, y, z, w) of a pure pitch."""
    return (0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta))


@st.composite
def good_imu(draw, stamp):
    """Draw a valid IMU sample of a trunk pitched by up to 1.5 rad."""
    gyro = (draw(RATE), draw(RATE), draw(RATE))
    return ImuSample(stamp, quaternion(draw(ANGLE)), gyro, (0.0, 0.0, 9.81))


def with_index(seq, i, value):
    out = list(seq)
    out[i] = value
    return tuple(out)


@st.composite
def bad_joints(draw, stamp):
    """Return ``(reason, sample)``: a valid joint sample with one defect of that reason."""
    base = draw(good_joints(stamp))
    names, pos, vel, eff = base.names, base.position, base.velocity, base.effort
    i = draw(st.integers(0, 3))
    kind = draw(st.sampled_from(['nan_value', 'nan_stamp', 'length', 'effort_length',
                                 'missing', 'renamed', 'duplicate', 'huge_angle', 'huge_rate',
                                 'wrong_type', 'name_type']))
    if kind == 'nan_value':
        field = draw(st.sampled_from(['position', 'velocity']))
        bad = with_index(pos if field == 'position' else vel, i, draw(NON_FINITE))
        return 'non_finite', JointSample(stamp, names, *((bad, vel) if field == 'position'
                                                         else (pos, bad)), eff)
    if kind == 'nan_stamp':
        return 'non_finite', JointSample(draw(NON_FINITE), names, pos, vel, eff)
    if kind == 'length':
        field = draw(st.sampled_from(['position', 'velocity']))
        changed = (pos if field == 'position' else vel)
        changed = changed[:-1] if draw(st.booleans()) else changed + (0.0,)
        return 'length_mismatch', JointSample(stamp, names, *(
            (changed, vel) if field == 'position' else (pos, changed)), eff)
    if kind == 'effort_length':
        return 'length_mismatch', JointSample(stamp, names, pos, vel,
                                              (0.0,) * draw(st.sampled_from([1, 3, 5])))
    if kind == 'missing':
        keep = [k for k in range(4) if k != i]
        return 'missing_joint', JointSample(stamp, tuple(names[k] for k in keep),
                                            tuple(pos[k] for k in keep),
                                            tuple(vel[k] for k in keep),
                                            tuple(eff[k] for k in keep) if eff else ())
    if kind == 'renamed':
        return 'missing_joint', JointSample(stamp, with_index(names, i, names[i] + '_x'),
                                            pos, vel, eff)
    if kind == 'duplicate':
        return 'duplicate_joint', JointSample(stamp, names + (names[i],), pos + (draw(ANGLE),),
                                              vel + (draw(RATE),), eff + (0.0,) if eff else ())
    if kind == 'huge_angle':
        huge = draw(st.floats(MAX_ANGLE, 1e300, exclude_min=True)) * draw(
            st.sampled_from([1, -1]))
        return 'out_of_range', JointSample(stamp, names, with_index(pos, i, huge), vel, eff)
    if kind == 'huge_rate':
        huge = draw(st.floats(MAX_RATE, 1e300, exclude_min=True)) * draw(
            st.sampled_from([1, -1]))
        return 'out_of_range', JointSample(stamp, names, pos, with_index(vel, i, huge), eff)
    if kind == 'wrong_type':
        junk = draw(st.sampled_from(['1.0', None, True, b'1', [1.0]]))
        return 'malformed', JointSample(stamp, names, with_index(pos, i, junk), vel, eff)
    return 'malformed', JointSample(stamp, with_index(names, i, draw(st.sampled_from(
        [None, 3, b'left_hip']))), pos, vel, eff)


@st.composite
def bad_imu(draw, stamp):
    """Return ``(reason, sample)``: a valid IMU sample with one defect of that reason."""
    base = draw(good_imu(stamp))
    q, w, a = base.orientation_xyzw, base.angular_velocity, base.linear_acceleration
    kind = draw(st.sampled_from(['zero_quat', 'scaled_quat', 'nan_quat', 'nan_gyro',
                                 'nan_accel', 'nan_stamp', 'quat_length', 'gyro_length',
                                 'accel_length', 'huge_gyro', 'wrong_type']))
    if kind == 'zero_quat':
        return 'bad_quaternion', ImuSample(stamp, (0.0, 0.0, 0.0, 0.0), w, a)
    if kind == 'scaled_quat':
        scale = draw(st.one_of(st.floats(1e-300, 1.0 - QUAT_TOL * 1.05),
                               st.floats(1.0 + QUAT_TOL * 1.05, 1e150)))
        return 'bad_quaternion', ImuSample(stamp, tuple(scale * v for v in q), w, a)
    i = draw(st.integers(0, 2))
    if kind == 'nan_quat':
        return 'non_finite', ImuSample(stamp, with_index(q, draw(st.integers(0, 3)),
                                                         draw(NON_FINITE)), w, a)
    if kind == 'nan_gyro':
        return 'non_finite', ImuSample(stamp, q, with_index(w, i, draw(NON_FINITE)), a)
    if kind == 'nan_accel':
        return 'non_finite', ImuSample(stamp, q, w, with_index(a, i, draw(NON_FINITE)))
    if kind == 'nan_stamp':
        return 'non_finite', ImuSample(draw(NON_FINITE), q, w, a)
    if kind == 'quat_length':
        return 'length_mismatch', ImuSample(stamp, q[:3] if draw(st.booleans())
                                            else q + (0.0,), w, a)
    if kind == 'gyro_length':
        return 'length_mismatch', ImuSample(stamp, q, w[:2] if draw(st.booleans())
                                            else w + (0.0,), a)
    if kind == 'accel_length':
        return 'length_mismatch', ImuSample(stamp, q, w, a[:2] if draw(st.booleans())
                                            else a + (0.0,))
    if kind == 'huge_gyro':
        huge = draw(st.floats(MAX_RATE, 1e300, exclude_min=True))
        return 'out_of_range', ImuSample(stamp, q, with_index(w, i, -huge), a)
    return 'malformed', ImuSample(stamp, q, with_index(w, i, draw(st.sampled_from(
        ['0.1', None, False]))), a)


def primed(stamp=1.0):
    """Return an estimator with a valid estimate at ``stamp``."""
    est = Estimator(MODEL)
    assert est.update_joints(JointSample(stamp, NAMES, (-0.6, 1.3, -0.6, 1.3), (0.0,) * 4))
    assert est.update_imu(ImuSample(stamp, quaternion(0.0), (0.0, 0.0, 0.0)))
    return est


def feed(est, sample, now=None):
    if isinstance(sample, JointSample):
        return est.update_joints(sample, now=now)
    return est.update_imu(sample, now=now)


def delta(before, after):
    return {k: after[k] - before[k] for k in REJECT_REASONS if after[k] != before[k]}


def assert_finite_state(state):
    for name in ('stamp', 'x', 'x_dot', 'theta', 'theta_dot', 'z', 'z_dot', 'q_hip', 'q_knee'):
        assert math.isfinite(getattr(state, name)), (name, state)


@settings(max_examples=600, deadline=None)
@given(st.one_of(bad_joints(2.0), bad_imu(2.0)))
def test_each_defect_is_rejected_with_its_reason_and_changes_nothing(case):
    reason, sample = case
    est = primed()
    before, counts = est.state, est.rejection_counts()
    assert feed(est, sample) is False
    assert delta(counts, est.rejection_counts()) == {reason: 1}
    assert est.state is before
    assert est.rejected == 1


@settings(max_examples=300, deadline=None)
@given(st.one_of(good_joints(2.0), good_imu(2.0)), st.floats(-1e6, 1e6), st.booleans())
def test_stamps_in_the_past_or_far_future_are_rejected(sample, offset, with_now):
    est = primed(stamp=2.0)
    before, counts = est.state, est.rejection_counts()
    stamp = 2.0 + offset
    moved = type(sample)(stamp, *(getattr(sample, f) for f in sample.__dataclass_fields__
                                  if f != 'stamp'))
    now = 2.0 if with_now else None
    accepted = feed(est, moved, now=now)
    if stamp < 2.0:
        expected = 'stale_stamp'
    elif with_now and stamp > now + FUTURE_TOL:
        expected = 'future_stamp'
    else:
        expected = None
    assert accepted is (expected is None)
    if expected is None:
        assert_finite_state(est.state)
    else:
        assert delta(counts, est.rejection_counts()) == {expected: 1}
        assert est.state is before


@st.composite
def harmless_joints(draw, stamp):
    """Return ``(clean, odd)``: a valid sample and the same with extra joints holding garbage."""
    clean = draw(good_joints(stamp))
    extra = draw(st.lists(st.sampled_from(['arm', 'neck', 'left_hip_x', '']), max_size=3,
                          unique=True))
    junk = st.one_of(NON_FINITE, st.floats(-1e300, 1e300))
    pos = clean.position + tuple(draw(junk) for _ in extra)
    vel = clean.velocity + tuple(draw(junk) for _ in extra)
    eff = () if not clean.effort or draw(st.booleans()) else \
        clean.effort + tuple(draw(junk) for _ in extra)
    return clean, JointSample(stamp, clean.names + tuple(extra), pos, vel, eff)


@settings(max_examples=300, deadline=None)
@given(harmless_joints(2.0), good_imu(2.0), st.floats(1.0 - 0.99 * QUAT_TOL,
                                                      1.0 + 0.99 * QUAT_TOL))
def test_harmless_oddities_are_accepted_with_the_same_estimate(joints, imu, scale):
    clean, odd = joints
    reference, fuzzed = primed(), primed()
    assert reference.update_imu(imu) and reference.update_joints(clean)
    scaled = ImuSample(imu.stamp, tuple(scale * v for v in imu.orientation_xyzw),
                       imu.angular_velocity, imu.linear_acceleration)
    assert fuzzed.update_imu(scaled) and fuzzed.update_joints(odd)
    assert fuzzed.rejected == 0
    a, b = reference.state, fuzzed.state
    for name in ('x', 'x_dot', 'theta', 'theta_dot', 'z', 'z_dot', 'q_hip', 'q_knee'):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-12, abs=1e-12), name


@settings(max_examples=300, deadline=None)
@given(st.floats(-MAX_ANGLE, MAX_ANGLE), st.floats(-MAX_RATE, MAX_RATE),
       st.floats(-MAX_RATE, MAX_RATE), st.integers(0, 3))
def test_huge_but_plausible_values_give_a_finite_estimate(angle, rate, gyro, i):
    est = primed()
    pos = with_index((-0.6, 1.3, -0.6, 1.3), i, angle)
    vel = with_index((0.0,) * 4, i, rate)
    assert est.update_joints(JointSample(2.0, NAMES, pos, vel))
    assert est.update_imu(ImuSample(2.0, quaternion(0.3), (0.0, gyro, 0.0)))
    assert_finite_state(est.state)


@st.composite
def stream(draw):
    """Draw good samples (increasing stamps, bursts) with one-defect garbage between."""
    events, stamp = [], 0.0
    last = {}  # stream -> stamp of its last good sample
    for _ in range(draw(st.integers(1, 30))):
        stamp += draw(st.sampled_from([0.0, 0.0, 0.001, 0.001, 0.002, 0.25, 3.0, 1000.0]))
        make = draw(st.sampled_from([good_joints, good_imu]))
        events.append(('good', draw(make(stamp))))
        last[make] = stamp
        for _ in range(draw(st.integers(0, 3))):
            defect = draw(st.sampled_from([bad_joints, bad_imu]))
            events.append(draw(defect(draw(st.floats(0.0, 2000.0)))))
        older = [m for m, t in last.items() if t > 0.0]
        if older and draw(st.integers(0, 3)) == 0:  # an old sample of one stream: stale
            make = draw(st.sampled_from(older))
            old = draw(st.floats(0.0, last[make], exclude_max=True))
            events.append(('stale_stamp', draw(make(old))))
    return events


@settings(max_examples=300, deadline=None)
@given(stream())
def test_garbage_interleaved_with_good_data_leaves_the_good_estimate(events):
    fuzzed, reference = Estimator(MODEL), Estimator(MODEL)
    expected = dict.fromkeys(REJECT_REASONS, 0)
    for reason, sample in events:
        accepted = feed(fuzzed, sample)
        if reason == 'good':
            assert accepted, sample
            assert feed(reference, sample)
        else:
            assert not accepted, (reason, sample)
            expected[reason] += 1
        assert fuzzed.state == reference.state
        if fuzzed.state is not None:
            assert_finite_state(fuzzed.state)
    assert fuzzed.rejection_counts() == expected


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=60),
       st.lists(st.floats(0.0, 10.0), min_size=1, max_size=60))
def test_bursts_and_gaps_accept_exactly_the_non_decreasing_stamps(offsets, clock):
    """With a clock, a sample is taken iff its stamp is not older and not too far ahead."""
    est = Estimator(MODEL)
    assert est.update_imu(ImuSample(0.0, quaternion(0.0), (0.0, 0.0, 0.0)))
    last, stale, future = 0.0, 0, 0
    rng = np.random.default_rng(len(offsets))
    now = 0.0
    for k, offset in enumerate(offsets):
        now += clock[k % len(clock)]
        stamp = max(0.0, now + offset) if rng.random() < 0.7 else last  # bursts: same stamp
        ok = est.update_joints(JointSample(stamp, NAMES, (-0.6, 1.3, -0.6, 1.3), (0.0,) * 4),
                               now=now)
        if stamp < last:
            stale += 1
            assert not ok
        elif stamp > now + FUTURE_TOL:
            future += 1
            assert not ok
        else:
            assert ok
            last = stamp
            assert est.last_joint_stamp == stamp
    counts = est.rejection_counts()
    assert (counts['stale_stamp'], counts['future_stamp']) == (stale, future)
    assert est.rejected == stale + future
