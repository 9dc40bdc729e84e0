"""
Checks shared by the end-to-end tests (no tests of its own).

``check_reflex`` asserts what the reflex is specified to do in an episode,
independently of whether the robot recovered: one disturbance at the push
with the right Table 1 case, a primitive planned from its frozen (estimated)
state, per-tick commands that match the plan, the hand-over to the LQR, one
commander per tick, no limit exceeded.
"""

import math

from hip_reflex.lipfm import LipfmState
from hip_reflex.solver import solve_primitive
import pytest
from test_e2e_harness import EXPECTED_CLASS


def seconds(duration):
    """Return a builtin_interfaces Duration or Time in seconds."""
    return duration.sec + duration.nanosec * 1e-9


def mean_torque(t_a, t_b, t_end, sign, tau_max, t0, t1):
    """Mean bang-bang-bang torque over [t0, t1) from the switching times."""
    total = 0.0
    for start, end, value in ((0.0, t_a, sign), (t_a, t_b, -sign), (t_b, t_end, sign)):
        total += value * tau_max * max(0.0, min(end, t1) - max(start, t0))
    return total / (t1 - t0)


def check_limits_and_single_commander(episode):
    """Every command finite and within limits; exactly one command per tick stamp."""
    model = episode.config.shared.model
    assert episode.commands, 'no effort commands'
    for command in episode.commands:
        assert len(command) == 4
        assert all(math.isfinite(e) for e in command), command
        assert abs(command[0]) <= model.hip_joint_limit + 1e-12, command
        assert abs(command[2]) <= model.hip_joint_limit + 1e-12, command
        assert abs(command[1]) <= model.knee_torque_limit + 1e-12, command
        assert abs(command[3]) <= model.knee_torque_limit + 1e-12, command
    stamps = [t[0] for t in episode.ticks]
    assert len(stamps) == len(set(stamps)), 'a tick stamp was commanded twice'
    assert episode.violations == 0
    assert len(episode.ticks) > 100
    # What the reflex logged per tick is what went over DDS, in order.
    received = iter(episode.commands)
    for stamp, _, efforts in episode.ticks:
        assert any(c == pytest.approx(list(efforts), abs=0.0) for c in received), \
            f'the command of the tick at {stamp} s never arrived'
    assert episode.sent == len(episode.ticks)


def check_classification(episode):
    """Check the first disturbance: the push, with the scenario's case and kind."""
    assert episode.disturbances, 'no disturbance detected'
    first = episode.disturbances[0]
    assert first['stamp [s]'] == pytest.approx(episode.ticks[0][0], abs=1e-9)
    case, kind = EXPECTED_CLASS[episode.name]
    assert int(first['case [1-8]']) == case
    assert int(first['kind [1=STB 2=ATB 3=UTB 4=PRATT]']) == kind


def check_reflex(episode):
    """Assert what primitive + LQR must do in the episode (not the outcome)."""
    check_limits_and_single_commander(episode)
    check_classification(episode)
    first = episode.disturbances[0]
    config = episode.config.shared
    frozen = LipfmState(first['x0 [m]'], first['x_dot0 [m/s]'], first['theta0 [rad]'],
                        first['theta_dot0 [rad/s]'])
    expected = solve_primitive(frozen, config.lipfm, kind='auto')
    assert episode.plans, 'no primitive planned'
    plan = episode.plans[0]
    t0 = seconds(plan.header.stamp)
    assert t0 == pytest.approx(first['stamp [s]'], abs=1e-9)
    times = [seconds(p.time_from_start) for p in plan.points]
    assert times == pytest.approx([0.0, *expected.switch_times()], abs=1e-9)
    t_a, t_b, t_end = expected.switch_times()
    # Until a second push (if any), the primitive commands [t0, t0 + T), then the LQR.
    until = episode.disturbances[1]['stamp [s]'] if len(episode.disturbances) > 1 \
        else math.inf
    period = 1.0 / config.tick.control_rate
    handed_over = False
    for stamp, commander, efforts in episode.ticks:
        if stamp >= until:
            break
        t = stamp - t0
        if t < t_end:
            assert commander == 'primitive', f'{commander} at t = {t}'
            tau = mean_torque(t_a, t_b, t_end, expected.sign, config.lipfm.tau_max, t,
                              t + period)
            # abs: nanosecond-rounded switching times move a 1 ms mean by <= 2e-5 N m.
            assert -2.0 * efforts[0] == pytest.approx(tau, abs=1e-4), f't = {t}'
        else:
            assert commander == 'lqr', f'{commander} at t = {t}'
            handed_over = True
    if until > t0 + t_end + 0.01 and not episode.fell:
        assert handed_over, 'no hand-over to the LQR'


def check_lqr_alone(episode):
    """Assert what the LQR alone must do: detection reported, no plan, LQR every tick."""
    check_limits_and_single_commander(episode)
    check_classification(episode)
    assert not episode.plans
    assert {t[1] for t in episode.ticks} == {'lqr'}
