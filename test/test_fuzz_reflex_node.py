"""
Property-based fuzzing of the composed ``reflex_node`` over real DDS.

A feeder node (``test_nodes_harness.Harness``) publishes malformed
``/joint_states`` and ``/imu/data`` between good ticks of a standing robot:
NaN and inf, wrong array lengths, missing or duplicated joint names, zero or
non-normalised quaternions, stamps in the past or the far future, huge
values, bursts of one
stamp and gaps.  Each defect is a valid message with one known fault, so its
rejection reason is known here.  Properties: the defect is rejected with that
reason, the next good tick gets exactly one command, every command that goes
out is finite and within the joint limits (also for huge values that are
plausible and accepted), and the counts reach ``/diagnostics``.  Parameters:
a bad value to any node is refused with a reason naming it and the old value
and config are kept.  ROS_DOMAIN_ID comes from the environment; every wait
is bounded; nothing asserts on timing.
"""

import math

from hip_reflex.nodes.reflex_node import ReflexNode
from hip_reflex.nodes.synthetic import sensor_messages
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
import pytest
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.parameter import Parameter
from test_nodes_harness import Harness, status_values

pytestmark = pytest.mark.ros

RATE = 200.0  # [Hz] control rate of these tests
DT = 1.0 / RATE  # [s] stamp spacing of the good ticks


def fuzz(examples):
    """Hypothesis settings of these tests: ``examples`` cases, no deadline."""
    return settings(max_examples=examples, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@pytest.fixture(scope='module')
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


class Rig:
    """A reflex_node, the feeder and a stamp counter that only moves forward."""

    def __init__(self, **overrides):
        values = {'control_rate': RATE, 'sensor_timeout': 5.0}
        values.update(overrides)
        self.reflex = ReflexNode(parameter_overrides=[Parameter(k, value=v)
                                                      for k, v in values.items()])
        self.model = self.reflex.parameters.config.model
        self.h = Harness(self.model, self.reflex.nodes(), lambda: self.estimator)
        self.stamp = 1.0  # [s]
        self.checked = 0  # commands already checked against the limits

    @property
    def estimator(self):
        return self.reflex.sensor_input.estimator

    def next_stamp(self):
        self.stamp += DT
        return self.stamp

    def good_tick(self, **state):
        """One good tick; return its commands."""
        return self.h.tick(self.next_stamp(), **state)

    def check_commands(self):
        """Every command so far: 4 finite efforts within the joint limits."""
        hip, knee = self.model.hip_torque_limit / 2.0, self.model.knee_torque_limit
        for data in self.h.commands[self.checked:]:
            assert len(data) == 4, data
            assert all(math.isfinite(v) for v in data), data
            assert abs(data[0]) <= hip and abs(data[2]) <= hip, data
            assert abs(data[1]) <= knee and abs(data[3]) <= knee, data
        self.checked = len(self.h.commands)

    def close(self):
        self.h.close()
        for node in self.reflex.nodes():
            node.destroy_node()


@pytest.fixture(scope='module')
def rig(ros):
    r = Rig()
    assert len(r.good_tick()) == 1
    yield r
    r.close()


NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])


@st.composite
def defect(draw, model, stamp, last_stamp):
    """Return ``(reason, joints or None, imu or None)``: one message with one fault."""
    joints, imu = sensor_messages(model, stamp)
    i = draw(st.integers(0, 3))
    kind = draw(st.sampled_from([
        'nan_position', 'nan_velocity', 'short', 'long', 'effort_length', 'missing',
        'duplicate', 'huge_angle', 'huge_rate', 'stale_joints', 'zero_quat', 'scaled_quat',
        'nan_quat', 'nan_gyro', 'nan_accel', 'huge_gyro', 'stale_imu', 'future_joints',
        'future_imu']))
    if kind in ('nan_position', 'nan_velocity', 'huge_angle', 'huge_rate'):
        values = list(joints.position if kind in ('nan_position', 'huge_angle')
                      else joints.velocity)
        if kind.startswith('nan'):
            values[i] = draw(NON_FINITE)
        else:
            limit = 100.0 if kind == 'huge_angle' else 1000.0
            values[i] = draw(st.floats(limit, 1e300, exclude_min=True)) * draw(
                st.sampled_from([1.0, -1.0]))
        if kind in ('nan_position', 'huge_angle'):
            joints.position = values
        else:
            joints.velocity = values
        return ('non_finite' if kind.startswith('nan') else 'out_of_range'), joints, None
    if kind in ('short', 'long'):
        field = draw(st.sampled_from(['position', 'velocity']))
        values = list(getattr(joints, field))
        setattr(joints, field, values[:-1] if kind == 'short' else values + [0.0])
        return 'length_mismatch', joints, None
    if kind == 'effort_length':
        joints.effort = [0.0] * draw(st.sampled_from([1, 3, 5]))
        return 'length_mismatch', joints, None
    if kind == 'missing':
        keep = [k for k in range(4) if k != i]
        joints.name = [joints.name[k] for k in keep]
        joints.position = [joints.position[k] for k in keep]
        joints.velocity = [joints.velocity[k] for k in keep]
        joints.effort = [joints.effort[k] for k in keep]
        return 'missing_joint', joints, None
    if kind == 'duplicate':
        joints.name = list(joints.name) + [joints.name[i]]
        joints.position = list(joints.position) + [draw(st.floats(-1.0, 1.0))]
        joints.velocity = list(joints.velocity) + [0.0]
        joints.effort = list(joints.effort) + [0.0]
        return 'duplicate_joint', joints, None
    if kind in ('future_joints', 'future_imu'):
        # Far ahead of the stream's own time base (more than the node's 1 h tolerance).
        ahead = sensor_messages(model, stamp + draw(st.floats(2.0 * 3600.0, 1.0e9)))
        return ('future_stamp',) + ((ahead[0], None) if kind == 'future_joints'
                                    else (None, ahead[1]))
    if kind in ('stale_joints', 'stale_imu'):
        # A fraction of the last accepted stamp (the strategy must not depend on it).
        old = sensor_messages(model, last_stamp * draw(st.floats(0.0, 0.999)))
        return ('stale_stamp',) + ((old[0], None) if kind == 'stale_joints' else (None, old[1]))
    q = imu.orientation
    if kind == 'zero_quat':
        q.x = q.y = q.z = q.w = 0.0
        return 'bad_quaternion', None, imu
    if kind == 'scaled_quat':
        scale = draw(st.one_of(st.floats(0.0, 0.985), st.floats(1.015, 1e100)))
        q.x, q.y, q.z, q.w = (scale * v for v in (q.x, q.y, q.z, q.w))
        return 'bad_quaternion', None, imu
    if kind == 'nan_quat':
        setattr(q, draw(st.sampled_from('xyzw')), draw(NON_FINITE))
        return 'non_finite', None, imu
    vector = imu.linear_acceleration if kind == 'nan_accel' else imu.angular_velocity
    axis = draw(st.sampled_from('xyz'))
    if kind == 'huge_gyro':
        setattr(vector, axis, draw(st.floats(1000.0, 1e300, exclude_min=True)))
        return 'out_of_range', None, imu
    setattr(vector, axis, draw(NON_FINITE))
    return 'non_finite', None, imu


@fuzz(150)
@given(st.data())
def test_malformed_samples_are_rejected_with_their_reason_and_the_node_keeps_commanding(
        rig, data):
    est = rig.estimator
    stamp = rig.next_stamp()
    last = min(est.last_joint_stamp, est.last_imu_stamp)
    reason, joints, imu = data.draw(defect(rig.model, stamp, last))
    counts, seen = est.rejection_counts(), est.rejected
    before = est.state
    if imu is not None:
        rig.h.imu_pub.publish(imu)
    if joints is not None:
        rig.h.joint_pub.publish(joints)
    assert rig.h.spin_until(lambda: est.rejected > seen, 3.0), 'the defect never arrived'
    after = est.rejection_counts()
    assert {k: after[k] - counts[k] for k in after if after[k] != counts[k]} == {reason: 1}
    assert est.state is before
    assert len(rig.h.tick(stamp)) == 1, 'no command for the good tick after a defect'
    rig.check_commands()


@fuzz(60)
@given(st.floats(-100.0, 100.0), st.floats(-1000.0, 1000.0), st.floats(-1000.0, 1000.0),
       st.floats(-1.5, 1.5), st.integers(0, 3))
def test_huge_but_plausible_values_give_finite_commands_within_limits(
        rig, angle, rate, gyro, pitch, i):
    stamp = rig.next_stamp()
    joints, imu = sensor_messages(rig.model, stamp, theta=pitch)
    position, velocity = list(joints.position), list(joints.velocity)
    position[i], velocity[i] = angle, rate
    joints.position, joints.velocity = position, velocity
    imu.angular_velocity.y = gyro
    seen = rig.estimator.accepted_joints
    out = rig.h.tick(stamp, joints=joints, imu=imu)
    assert rig.estimator.accepted_joints == seen + 1
    assert len(out) == 1
    rig.check_commands()
    # Back to good data: still one command per tick.
    for _ in range(2):
        assert len(rig.good_tick()) == 1
    rig.check_commands()


@fuzz(25)
@given(st.lists(st.sampled_from([0.0, 0.0, 0.25 * DT, DT, DT, 3.0, 1000.0]), min_size=1,
                max_size=12))
def test_bursts_and_gaps_one_command_per_tick_the_rate_bound_skips_the_rest(rig, steps):
    assert len(rig.good_tick()) == 1  # a known last tick
    last_tick, expected = rig.stamp, 0
    before = len(rig.h.commands)
    for step in steps:
        rig.stamp += step
        due = rig.stamp - last_tick >= 0.9 * DT  # the rate bound: 0.9 / control_rate
        expected += due
        last_tick = rig.stamp if due else last_tick
        rig.h.tick(rig.stamp, expect_command=due)
    rig.h.spin_for(0.02)
    assert len(rig.h.commands) - before == expected
    rig.check_commands()


def test_rejections_are_counted_in_diagnostics(rig):
    h, est = rig.h, rig.estimator
    stamp = rig.next_stamp()
    joints, imu = sensor_messages(rig.model, stamp)
    joints.velocity = [math.nan] * 4
    imu.orientation.w = 0.0
    seen = est.rejected
    h.imu_pub.publish(imu)
    h.joint_pub.publish(joints)
    assert h.spin_until(lambda: est.rejected >= seen + 2, 3.0)
    assert len(rig.good_tick()) == 1
    counts = {f'rejected_{k}': str(v) for k, v in est.rejection_counts().items() if v}
    assert counts['rejected_non_finite'] != '0' and counts['rejected_bad_quaternion'] != '0'

    def shown():
        status = h.last_status('reflex_node')
        values = status_values(status) if status else {}
        return all(values.get(k) == v for k, v in counts.items())
    assert h.spin_until(shown, 3.0), (counts, status_values(h.last_status('reflex_node')))
    values = status_values(h.last_status('reflex_node'))
    assert values.get('guard_nonfinite', '0') == '0' and values.get('guard_clamped', '0') == '0'
    assert rig.reflex.commands_per_tick_violations == 0


def test_a_far_future_stamp_does_not_lock_out_the_good_stream(ros):
    r = Rig()
    try:
        assert len(r.good_tick()) == 1
        future, imu = sensor_messages(r.model, r.stamp + 1.0e6)
        r.h.imu_pub.publish(imu)
        r.h.joint_pub.publish(future)
        r.h.spin_for(0.1)
        out = [len(r.h.tick(r.next_stamp(), expect_command=False)) for _ in range(5)]
        r.check_commands()
        assert sum(out) >= 4, f'commands per good tick after the future stamp: {out}'
        assert r.estimator.rejection_counts()['future_stamp'] >= 1
    finally:
        r.close()


# ------------------------------------------------------------------------ parameters
def _numeric_parameters(node):
    """Return ``{name: (low, high, type)}`` of the node's numeric parameters with a range."""
    out = {}
    for name in node.list_parameters([], 0).names:
        if name == 'use_sim_time':
            continue
        descriptor = node.describe_parameter(name)
        ranges = descriptor.floating_point_range or descriptor.integer_range
        if descriptor.type in (ParameterType.PARAMETER_DOUBLE,
                               ParameterType.PARAMETER_DOUBLE_ARRAY) and ranges:
            out[name] = (ranges[0].from_value, ranges[0].to_value, descriptor.type)
    return out


def _same(a, b):
    try:
        return list(a) == list(b)
    except TypeError:
        return a == b


@fuzz(150)
@given(st.data())
def test_bad_parameters_are_refused_naming_them_and_the_old_value_is_kept(rig, data):
    node = data.draw(st.sampled_from(rig.reflex.nodes()))
    params = _numeric_parameters(node)
    name = data.draw(st.sampled_from(sorted(params)))
    low, high, kind = params[name]
    bad = data.draw(st.one_of(
        NON_FINITE,
        st.floats(-1e300, low, exclude_max=True),
        st.floats(high, 1e300, exclude_min=True) if high < 1e300 else NON_FINITE,
        st.sampled_from(['fast', True])))
    old = node.get_parameter(name).value
    if kind == ParameterType.PARAMETER_DOUBLE_ARRAY and not isinstance(bad, (str, bool)):
        value = list(old)
        value[data.draw(st.integers(0, len(value) - 1))] = bad
    else:
        value = bad
    config = node.parameters.config
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful, (node.get_name(), name, value)
    if isinstance(bad, (str, bool)):
        # Refused by rclpy's descriptor type check before the node's callback; its
        # reason gives the types but not the name (rclpy 7.1.6).
        assert 'Wrong parameter type' in result.reason, result.reason
    else:
        assert name in result.reason, result.reason
    assert _same(node.get_parameter(name).value, old)
    assert node.parameters.config is config
    assert len(rig.good_tick()) == 1
    rig.check_commands()


@fuzz(40)
@given(st.floats(0.0, 100.0), st.floats(0.0, 100.0), st.floats(0.001, 10.0))
def test_a_parameter_set_with_one_bad_or_inconsistent_value_changes_nothing(
        rig, clear, trigger, timeout):
    """Atomically: a good value next to a bad one is not applied either."""
    node = rig.reflex.classifier
    old = {name: node.get_parameter(name).value
           for name in ('detection.s_clear', 'detection.s_trigger', 'sensor_timeout')}
    config = node.parameters.config
    result = node.set_parameters_atomically([
        Parameter('sensor_timeout', value=timeout),
        Parameter('detection.s_clear', value=max(clear, trigger)),
        Parameter('detection.s_trigger', value=min(clear, trigger))])
    assert not result.successful  # s_clear must stay below s_trigger
    assert 'detection.s_clear' in result.reason or 'detection.s_trigger' in result.reason, \
        result.reason
    for name, value in old.items():
        assert node.get_parameter(name).value == value, name
    assert node.parameters.config is config
    assert len(rig.good_tick()) == 1
