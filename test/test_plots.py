"""Tests of episode (measures) and hip_reflex.eval.plots on exact LIPFM episodes."""

import math

from hip_reflex.eval.episode import (Episode, EpisodeError, measure, MIN_SETTLED, PlanInfo, Push,
                                     RECOVERED_S, recovery_time)
from hip_reflex.eval.plots import phase_portrait, PlotError, time_series
from hip_reflex.model.lipfm import propagate, stable_offset
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.planning.solver import solve_primitive
import numpy as np
import pytest

PARAMS = RobotModel().lipfm_params()
DT = 0.001


def stb_episode(duration=3.0, controller='primitive_lqr'):
    """Return the paper's STB push on the exact LIPFM under its STB primitive (no LQR)."""
    state = (0.005, 0.2, 0.0, 0.0)
    primitive = solve_primitive(state, PARAMS, 'auto')
    t = np.arange(0.0, min(duration, primitive.T), DT)
    traj = propagate(state, PARAMS, primitive, t)
    episode = Episode('STB', controller, Push(dx=0.005, dx_dot=0.2), PARAMS.omega)
    episode.set_truth(t, traj[:, 0], traj[:, 1], traj[:, 2], traj[:, 3],
                      np.full(t.size, 0.4))
    episode.set_commands(t, primitive.torque(t))
    episode.plan = PlanInfo(primitive.kind, 0.0, primitive.T, primitive.a, primitive.b, 12.0)
    return episode, primitive


def decaying_episode(s0=0.05, rate=2.0, duration=4.0):
    """S = s0 exp(-rate t) with the trunk upright: recovered once s0 e^{-rate t} < 0.01."""
    t = np.arange(0.0, duration, DT)
    s = s0 * np.exp(-rate * t)
    episode = Episode('X', 'lqr', Push(dx_dot=s0), PARAMS.omega)
    zeros = np.zeros(t.size)
    episode.set_truth(t, zeros, s, zeros, zeros, zeros + 0.4)
    return episode


def test_recovery_time_matches_the_closed_form_crossing():
    episode = decaying_episode(0.05, 2.0)
    expected = math.log(0.05 / RECOVERED_S) / 2.0
    assert recovery_time(episode) == pytest.approx(expected, abs=DT)
    m = measure(episode)
    assert m.recovered and m.final_s == pytest.approx(0.05 * math.exp(-2.0 * episode.t[-1]))


def test_not_recovered_when_fallen_unsettled_or_settled_too_briefly():
    episode = decaying_episode()
    episode.fell = True
    assert math.isnan(recovery_time(episode))
    # Crossing 0.1 s before the end: settled less than MIN_SETTLED.
    rate = 2.0
    end = math.log(0.05 / RECOVERED_S) / rate + 0.5 * MIN_SETTLED
    assert math.isnan(recovery_time(decaying_episode(0.05, rate, end)))
    # Trunk pitch rate spoils the test at the very end.
    late = decaying_episode()
    late.theta_dot[-1] = 0.1
    assert math.isnan(recovery_time(late)) and not measure(late).recovered


def test_exact_stb_primitive_ends_on_the_stable_orbit_with_the_trunk_upright():
    episode, primitive = stb_episode()
    m = measure(episode)
    assert m.peak_tau == pytest.approx(PARAMS.tau_max)
    # Peak pitch of the STB (a = 1/4, b = 3/4) at T/2: sigma T^2 / 16.
    assert m.peak_theta == pytest.approx(PARAMS.sigma * primitive.T ** 2 / 16.0, rel=1e-3)
    end = propagate((0.005, 0.2, 0.0, 0.0), PARAMS, primitive, primitive.T)
    assert abs(stable_offset(end, PARAMS)) < 1e-9
    assert episode.plan.switch_times() == pytest.approx(primitive.switch_times())


def test_episode_validation_names_the_field():
    with pytest.raises(EpisodeError, match='omega must be finite'):
        Episode('S', 'c', Push(), -1.0)
    episode = Episode('S', 'c', Push(), 3.0)
    with pytest.raises(EpisodeError, match='x has 2 samples, t has 3'):
        episode.set_truth([0, 1, 2], [0, 1], [0, 1, 2], [0, 1, 2], [0, 1, 2], [0, 1, 2])
    with pytest.raises(EpisodeError, match='t must be strictly increasing'):
        episode.set_truth([0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0])
    with pytest.raises(EpisodeError, match='theta has non-finite'):
        episode.set_truth([0, 1], [0, 0], [0, 0], [0, math.nan], [0, 0], [0, 0])
    with pytest.raises(EpisodeError, match='Push.dx_dot must be a finite number'):
        Push(dx_dot=math.inf)
    assert Push(dx=0.005, pitch=0.75).describe() == 'dx = 0.005 m, pitch = 0.75 rad'


def _png(path):
    from matplotlib import image
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    return image.imread(str(path))


def test_pictures_are_written_and_show_the_episodes(tmp_path):
    stb, _ = stb_episode()
    lqr = decaying_episode()
    one = _png(phase_portrait([stb], tmp_path / 'one.png', 'STB'))
    two = _png(phase_portrait([stb, lqr], tmp_path / 'two.png', 'STB'))
    assert one.shape == two.shape and one.shape[0] > 300
    assert not np.array_equal(one, two)  # the second trajectory is drawn
    series = _png(time_series([stb, lqr], tmp_path / 'series.png'))
    assert series.shape[0] > series.shape[1] * 0.8  # three stacked panels
    # Without the plan the switching-time lines are gone: the picture differs.
    stb.plan = None
    assert not np.array_equal(series, _png(time_series([stb, lqr], tmp_path / 's2.png')))


def test_picture_errors(tmp_path):
    with pytest.raises(PlotError, match='no episodes'):
        phase_portrait([], tmp_path / 'x.png')
    with pytest.raises(PlotError, match='no ground-truth samples'):
        time_series([Episode('S', 'c', Push(), 3.0)], tmp_path / 'x.png')
    with pytest.raises(PlotError, match='PNG'):
        phase_portrait([decaying_episode()], tmp_path / 'x.jpg')
