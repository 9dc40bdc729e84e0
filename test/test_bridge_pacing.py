"""Tests of realtime pacing, the lockstep gate and the real-time factor meter."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from sim_bridge.pacing import LockstepGate, RealTimeFactorMeter, RealtimePacer


def run_pacer(pacer, wall_times, time_step):
    """Drive a pacer like the node's timer; return the simulation time reached."""
    sim = 0.0
    for wall in wall_times:
        sim += pacer.steps_due(wall, sim) * time_step
    return sim


@pytest.mark.parametrize('kwargs, name', [
    ({'time_step': 0.0}, 'time_step'),
    ({'time_step': math.nan}, 'time_step'),
    ({'time_step': 0.001, 'max_catch_up_steps': 0}, 'max_catch_up_steps'),
    ({'time_step': 0.001, 'max_catch_up_steps': 1.5}, 'max_catch_up_steps'),
    ({'time_step': 0.001, 'real_time_factor': -1.0}, 'real_time_factor'),
])
def test_pacer_validates(kwargs, name):
    with pytest.raises(ValueError, match=name):
        RealtimePacer(**kwargs)


def test_first_call_anchors():
    pacer = RealtimePacer(0.001)
    assert pacer.steps_due(100.0, 0.0) == 0
    assert pacer.steps_due(100.0005, 0.0) == 0
    assert pacer.steps_due(100.001, 0.0) == 1
    assert pacer.steps_due(100.0035, 0.001) == 2


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(1e-5, 0.004), min_size=1, max_size=300),
       st.sampled_from([0.001, 0.002, 0.0005]), st.sampled_from([0.5, 1.0, 2.0]))
def test_pacer_tracks_wall_clock_within_one_step(gaps, time_step, factor):
    # Gaps up to 4 ms never exceed the catch-up limit here, so nothing is dropped
    # and the simulation lags the scaled wall clock by less than one step.
    pacer = RealtimePacer(time_step, max_catch_up_steps=100, real_time_factor=factor)
    walls = [0.0]
    for gap in gaps:
        walls.append(walls[-1] + gap)
    sim = run_pacer(pacer, walls, time_step)
    lag = factor * walls[-1] - sim
    assert -1e-9 <= lag < time_step * (1 + 1e-6)
    assert pacer.dropped_steps == 0


def test_pacer_drops_excess_and_does_not_owe_it():
    pacer = RealtimePacer(0.001, max_catch_up_steps=5)
    pacer.steps_due(0.0, 0.0)
    assert pacer.steps_due(0.1, 0.0) == 5       # 100 due, 5 taken
    assert pacer.dropped_steps == 95
    assert pacer.steps_due(0.1, 0.005) == 0     # not owed any more
    assert pacer.steps_due(0.101, 0.005) == 1


def test_pacer_restart_reanchors():
    pacer = RealtimePacer(0.001)
    pacer.steps_due(0.0, 0.0)
    pacer.start(10.0, 3.0)
    assert pacer.steps_due(10.0, 3.0) == 0
    assert pacer.steps_due(10.002, 3.0) == 2


def test_gate_steps_once_per_published_state():
    gate = LockstepGate(0.05)
    assert not gate.waiting
    assert not gate.on_command()        # nothing published yet
    gate.published(1.0)
    assert gate.waiting
    assert gate.on_command()
    assert not gate.on_command()        # second command for the same tick
    assert not gate.timeout_due(5.0)    # not waiting, so no timeout either
    assert gate.command_count == 1 and gate.timeout_count == 0


def test_gate_timeout():
    gate = LockstepGate(0.05)
    gate.published(1.0)
    assert gate.seconds_until_timeout(1.02) == pytest.approx(0.03)
    assert not gate.timeout_due(1.049)
    assert gate.timeout_due(1.05)
    assert not gate.waiting
    assert not gate.on_command()        # the wait was consumed by the timeout
    assert gate.timeout_count == 1
    assert gate.seconds_until_timeout(2.0) is None


def test_gate_validates():
    with pytest.raises(ValueError, match='lockstep_timeout'):
        LockstepGate(0.0)


def test_meter():
    meter = RealTimeFactorMeter()
    assert meter.sample(0.0, 0.0) is None
    assert meter.sample(2.0, 10.0) == pytest.approx(5.0)
    assert meter.sample(2.0, 11.0) is None      # no wall time passed
    assert meter.sample(3.0, 11.5) == pytest.approx(0.5)
