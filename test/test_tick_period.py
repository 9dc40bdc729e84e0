"""Tests of hip_reflex.estimation.tick_period (the measured tick period)."""

from hip_reflex.estimation.tick_period import TickPeriod
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest


def test_nominal_until_three_intervals_then_the_median():
    ticks = TickPeriod(0.001)
    for k, stamp in enumerate((0.0, 0.002, 0.004)):
        ticks.tick(stamp)
        assert ticks.period == 0.001  # fewer than three intervals
    ticks.tick(0.006)
    assert ticks.period == pytest.approx(0.002)


@settings(max_examples=30, deadline=None)
@given(period=st.floats(1e-4, 0.05), gap=st.integers(2, 50), at=st.integers(5, 30))
def test_a_single_gap_is_counted_and_does_not_move_the_period(period, gap, at):
    ticks = TickPeriod(0.001)
    stamps = [k * period for k in range(at)]
    stamps += [stamps[-1] + gap * period + k * period for k in range(20)]
    missed = [ticks.tick(s) for s in stamps]
    assert ticks.period == pytest.approx(period, rel=1e-9)
    assert missed[at] == gap - 1 and sum(missed[at + 1:]) == 0
    assert ticks.missed == sum(missed) >= gap - 1


def test_a_sustained_change_of_rate_is_followed():
    ticks = TickPeriod(0.001)
    stamps = [k * 0.001 for k in range(30)]
    stamps += [stamps[-1] + k * 0.004 for k in range(1, 30)]
    for s in stamps:
        ticks.tick(s)
    assert ticks.period == pytest.approx(0.004)


def test_a_repeated_stamp_is_ignored_and_time_going_back_re_anchors():
    ticks = TickPeriod(0.001)
    assert [ticks.tick(s) for s in (1.0, 1.0, 1.001)] == [0, 0, 0]
    # A new time base (a restarted simulator): measured from its first stamp on.
    assert [ticks.tick(s) for s in (0.5, 0.501, 0.502)] == [0, 0, 0]
    assert ticks.missed == 0


@pytest.mark.parametrize('nominal, window, word', [
    (0.0, 15, 'nominal'), (float('nan'), 15, 'nominal'), (0.001, 2, 'window'),
    (0.001, 3.0, 'window'), (0.001, True, 'window')])
def test_bad_settings_are_refused_naming_them(nominal, window, word):
    with pytest.raises(ValueError, match=f'TickPeriod.{word}'):
        TickPeriod(nominal, window)
