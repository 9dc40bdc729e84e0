"""
Closed-loop reflex on the simulated SEA biped without ROS: one episode per case.

Recovery is the test of ``hip_reflex.eval.recovery`` on the ground truth; no timing assertions
(simulated time only).
"""

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.eval.evaluation import (controller_config, PAPER_SCENARIOS, Push,
                                        recovery_time, run_episode)
from hip_reflex.planning.solver import solve_primitive
import numpy as np
import pytest

pytest.importorskip('pybullet')


@pytest.fixture(scope='module')
def plant():
    from sim_bridge.plant import BipedPlant
    with BipedPlant() as p:
        yield p


def test_recovery_time_is_the_start_of_the_final_recovered_spell():
    w = 5.0
    time = np.arange(0.0, 2.0, 0.001)
    truth = np.zeros((time.size, 4))
    truth[:700, 2] = 0.02  # pitch outside the 0.01 rad band until 0.7 s
    truth[900:950, 3] = 0.06  # a blip of pitch rate at 0.9-0.95 s
    assert recovery_time(time, truth, w) == pytest.approx(0.95)
    truth[1600:, 1] = 0.02  # not recovered at the end
    assert recovery_time(time, truth, w) is None
    truth[1600:, 1] = 0.0
    assert recovery_time(time[:1300], truth[:1300], w, hold=0.5) is None  # too short to tell


@pytest.mark.parametrize('name', ['STB', 'ATB', 'UTB'])
def test_closed_loop_reflex_recovers_every_paper_push(plant, name):
    result = run_episode(controller_config('closed_loop'), PAPER_SCENARIOS[name], duration=3.5,
                         seed=0, plant=plant)
    assert not result.fallen
    assert result.recovered, f'{name}: not recovered in 3.5 s'
    assert result.events == 1
    assert 'PRIMITIVE' in result.modes and result.modes[-1] == 'STANDING'
    # Cold start (no push seen yet): the LQR answers first while the torque gains are
    # identified (at most cold_wait), then one primitive and one hand-over, no chatter.
    first = result.modes.index('PRIMITIVE')
    assert first * 0.001 <= AdaptationConfig().cold_wait + 1e-9
    assert result.mode_switches == (2 if first else 1)
    assert np.max(np.abs(result.tau)) <= IDENTIFIED.tau_max + 1e-9


def test_closed_loop_reflex_beats_the_tuned_lqr_on_the_utb_push(plant):
    scenario = PAPER_SCENARIOS['UTB']
    reflex = run_episode(controller_config('closed_loop'), scenario, duration=3.5, seed=0,
                         plant=plant, record=False)
    lqr = run_episode(controller_config('lqr'), scenario, duration=3.5, seed=0, plant=plant,
                      record=False)
    assert reflex.recovered and lqr.recovered
    assert reflex.recovery_time < lqr.recovery_time


def test_second_push_during_the_primitive_inside_the_region_is_recovered(plant):
    # STB push, then a trunk push of 0.5 rad/s at 0.6 s while the primitive runs.
    second = (0.6, 0.0, 0.5)
    result = run_episode(controller_config('closed_loop'), PAPER_SCENARIOS['STB'], duration=3.5,
                         seed=0, plant=plant, second_push=second)
    combined = tuple(result.truth[int(round(second[0] / 0.001))])
    # The combined state is inside the model's region under the planner's pitch limit.
    solve_primitive(combined, IDENTIFIED, 'UTB', theta_max=1.25)
    assert result.events == 2
    assert not result.fallen and result.recovered


def test_bad_push_is_rejected():
    with pytest.raises(ValueError, match='push must be'):
        run_episode(controller_config('lqr'), {'x': 0.0})
    with pytest.raises(ValueError, match='duration'):
        run_episode(controller_config('lqr'), Push(), duration=0.0)
