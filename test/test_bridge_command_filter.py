"""Tests of the effort-command validation and hold/timeout logic (no ROS)."""

import array
import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from sim_bridge.command_filter import CommandFilter, CommandRejected, validate_efforts

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


def test_validate_accepts_float64multiarray_data():
    data = array.array('d', [1.0, -2.5, 0.0, 3.25])  # what rclpy hands over
    efforts = validate_efforts(data, 4)
    np.testing.assert_array_equal(efforts, [1.0, -2.5, 0.0, 3.25])
    assert efforts.shape == (4,)


@pytest.mark.parametrize('length', [0, 1, 3, 5, 8])
def test_validate_rejects_wrong_length_with_both_lengths(length):
    with pytest.raises(CommandRejected, match=f'has {length} values, expected 4'):
        validate_efforts([0.0] * length, 4)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('index', [0, 2, 3])
def test_validate_names_the_first_non_finite_index(bad, index):
    data = [1.0, 2.0, 3.0, 4.0]
    data[index] = bad
    with pytest.raises(CommandRejected, match=rf'data\[{index}\] = .* is not finite'):
        validate_efforts(data, 4)


def test_validate_rejects_non_numeric():
    with pytest.raises(CommandRejected, match='not numeric'):
        validate_efforts(['a', 'b'], 2)


def test_rejected_is_a_value_error():
    assert issubclass(CommandRejected, ValueError)


@pytest.mark.parametrize('kwargs, message', [
    ({'joint_count': 0, 'command_timeout': 0.1}, 'joint_count'),
    ({'joint_count': 2.5, 'command_timeout': 0.1}, 'joint_count'),
    ({'joint_count': 4, 'command_timeout': 0.0}, 'command_timeout'),
    ({'joint_count': 4, 'command_timeout': -1.0}, 'command_timeout'),
    ({'joint_count': 4, 'command_timeout': math.nan}, 'command_timeout'),
    ({'joint_count': 4, 'command_timeout': math.inf}, 'command_timeout'),
])
def test_constructor_validates(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CommandFilter(**kwargs)


def test_zero_before_first_command():
    f = CommandFilter(4, 0.1)
    np.testing.assert_array_equal(f.efforts(0.0), np.zeros(4))
    status = f.status(0.0)
    assert not status.received and not status.timed_out and status.command_age is None


@settings(max_examples=50, deadline=None)
@given(st.lists(finite, min_size=3, max_size=3), st.floats(0.001, 10.0),
       st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_holds_until_timeout_then_zero(command, timeout, t0, fraction):
    f = CommandFilter(3, timeout)
    f.submit(command, t0)
    within = t0 + fraction * timeout
    np.testing.assert_array_equal(f.efforts(within), command)
    assert not f.timed_out(within)
    after = t0 + timeout * 1.001 + 1e-9
    np.testing.assert_array_equal(f.efforts(after), np.zeros(3))
    assert f.timed_out(after)
    assert f.status(after).command_age == pytest.approx(after - t0)


def test_rejected_command_keeps_the_held_one_and_counts():
    f = CommandFilter(2, 0.5)
    f.submit([1.0, 2.0], 0.0)
    with pytest.raises(CommandRejected):
        f.submit([1.0], 0.1)
    with pytest.raises(CommandRejected):
        f.submit([math.nan, 1.0], 0.2)
    np.testing.assert_array_equal(f.efforts(0.3), [1.0, 2.0])
    status = f.status(0.3)
    assert status.accepted_count == 1
    assert status.rejected_count == 2
    assert 'data[0] = nan is not finite' in status.last_rejection
    # The age is that of the last *accepted* command.
    assert status.command_age == pytest.approx(0.3)


def test_new_command_restarts_the_timeout():
    f = CommandFilter(1, 0.1)
    f.submit([5.0], 0.0)
    f.submit([6.0], 0.09)
    np.testing.assert_array_equal(f.efforts(0.15), [6.0])
    np.testing.assert_array_equal(f.efforts(0.2), [0.0])


def test_reset_forgets_command_keeps_counters():
    f = CommandFilter(1, 1.0)
    f.submit([5.0], 0.0)
    with pytest.raises(CommandRejected):
        f.submit([], 0.0)
    f.reset()
    np.testing.assert_array_equal(f.efforts(0.0), [0.0])
    status = f.status(0.0)
    assert not status.received
    assert status.accepted_count == 1 and status.rejected_count == 1


def test_returned_efforts_are_copies():
    f = CommandFilter(2, 1.0)
    source = [1.0, 2.0]
    f.submit(source, 0.0)
    out = f.efforts(0.0)
    out[0] = 99.0
    source[1] = 99.0
    np.testing.assert_array_equal(f.efforts(0.0), [1.0, 2.0])


def test_timeout_can_be_changed_and_is_validated():
    f = CommandFilter(1, 1.0)
    f.submit([1.0], 0.0)
    f.command_timeout = 0.1
    assert f.timed_out(0.2)
    with pytest.raises(ValueError, match='command_timeout'):
        f.command_timeout = True
