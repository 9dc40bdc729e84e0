"""
Checks shared by the end-to-end tests (no tests of its own).

``check_reflex`` asserts what the open-loop reflex (``controller:
open_loop``) is specified to do in an episode, independently of whether the
robot recovered: one disturbance at the push with the right Table 1 case, a
primitive planned from its frozen (estimated) state with the Commander's
budget and limits (or the best-effort bang when there is none), per-tick
commands that match the plan, the hand-over to the LQR, one commander per
tick, no limit exceeded.  ``check_closed_loop`` does the same for the default
closed-loop reflex (plan at the push, the follower commands from the push tick
until a state-based hand-over, at most the Commander's re-entries after it);
``check_lqr_alone`` for the LQR alone.
"""

import math

from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.model.lipfm import LipfmState
from hip_reflex.planning.solver import solve_primitive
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
    """Assert what the open-loop primitive + LQR must do in the episode (not the outcome)."""
    check_limits_and_single_commander(episode)
    check_classification(episode)
    first = episode.disturbances[0]
    config = episode.config.shared
    commander = episode.config.commander
    frozen = LipfmState(first['x0 [m]'], first['x_dot0 [m/s]'], first['theta0 [rad]'],
                        first['theta_dot0 [rad/s]'])
    assert episode.plans, 'no primitive planned'
    plan = episode.plans[0]
    t0 = seconds(plan.header.stamp)
    assert t0 == pytest.approx(first['stamp [s]'], abs=1e-9)
    times = [seconds(p.time_from_start) for p in plan.points]
    until = episode.disturbances[1]['stamp [s]'] if len(episode.disturbances) > 1 \
        else math.inf
    period = 1.0 / config.tick.control_rate
    try:
        expected = solve_primitive(frozen, episode.config.plan_params, kind='auto',
                                   theta_max=commander.theta_max, mu=commander.mu)
    except UnrecoverableDisturbance:
        expected = None
    if expected is None:
        # No admissible primitive: the best effort tau = sgn(S) tau_max, at most
        # best_effort_duration, then the LQR.
        assert times == pytest.approx([0.0, episode.config.best_effort_duration], abs=1e-9)
        bang = [t for t in episode.ticks if t[1] == 'primitive' and t[0] < until]
        assert bang and bang[0][0] == pytest.approx(t0, abs=1e-9)
        assert all(-2.0 * e[0] == pytest.approx(math.copysign(config.lipfm.tau_max, -2.0 * e[0]))
                   for _, _, e in bang)
        assert bang[-1][0] - t0 < episode.config.best_effort_duration + period
        later = [t[1] for t in episode.ticks if bang[-1][0] < t[0] < until]
        assert set(later) <= {'lqr'}
        return
    assert times == pytest.approx([0.0, *expected.switch_times()], abs=1e-9)
    t_a, t_b, t_end = expected.switch_times()
    # Until a second push (if any), the primitive commands [t0, t0 + T), then the LQR.
    handed_over = False
    for stamp, commander_name, efforts in episode.ticks:
        if stamp >= until:
            break
        t = stamp - t0
        if t < t_end:
            assert commander_name == 'primitive', f'{commander_name} at t = {t}'
            if t + period <= t_end:  # the last tick blends in the LQR's torque
                tau = mean_torque(t_a, t_b, t_end, expected.sign, expected.tau_max, t,
                                  t + period)
                # abs: nanosecond-rounded switching times move a 1 ms mean by <= 2e-5 N m.
                assert -2.0 * efforts[0] == pytest.approx(tau, abs=1e-4), f't = {t}'
        else:
            assert commander_name == 'lqr', f'{commander_name} at t = {t}'
            handed_over = True
    if until > t0 + t_end + 0.01 and not episode.fell:
        assert handed_over, 'no hand-over to the LQR'


#: Re-plans per push after a closed-loop hand-over (hip_reflex.control.commander's limit).
MAX_REENTRIES = 2


def check_closed_loop(episode):
    """Assert what the closed-loop reflex must do in the episode (not the outcome)."""
    check_limits_and_single_commander(episode)
    check_classification(episode)
    first = episode.disturbances[0]
    assert episode.plans, 'no primitive planned'
    planned = seconds(episode.plans[0].header.stamp)
    sources = [t[1] for t in episode.ticks]
    adaptation = episode.config.commander.adaptation
    if adaptation.enabled and adaptation.cold_samples:
        # Cold start (the first push since start): the LQR answers until the push's
        # response is identified, at most cold_wait; then the plan, from that tick's state.
        assert first['stamp [s]'] - 1e-9 <= planned <= first['stamp [s]'] \
            + adaptation.cold_wait + 1e-9
        waited = [t[1] for t in episode.ticks if t[0] < planned - 1e-9]
        assert set(waited) <= {'lqr'}
        assert sources[len(waited)] == 'primitive'
    else:
        # Planned and commanded in the push tick (the first tick after the reset).
        assert planned == pytest.approx(first['stamp [s]'], abs=1e-9)
        assert sources[0] == 'primitive'
    hand_overs = sum(1 for a, b in zip(sources, sources[1:]) if (a, b) == ('primitive', 'lqr'))
    if not episode.fell:
        assert sources[-1] == 'lqr', 'the follower never handed over'
        assert 1 <= hand_overs <= 1 + MAX_REENTRIES * len(episode.disturbances)
    # Each hip gets -tau/2 of a torque within the limit.
    tau_max = episode.config.shared.lipfm.tau_max
    for _, _, efforts in episode.ticks:
        assert efforts[0] == pytest.approx(efforts[2], abs=1e-12)
        assert abs(2.0 * efforts[0]) <= tau_max + 1e-9


def check_lqr_alone(episode):
    """Assert what the LQR alone must do: detection reported, no plan, LQR every tick."""
    check_limits_and_single_commander(episode)
    check_classification(episode)
    assert not episode.plans
    assert {t[1] for t in episode.ticks} == {'lqr'}
