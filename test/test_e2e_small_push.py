"""
End to end: a small push (S0 <= 0.15 Phi) must be recovered, on sim time.

The reflex runs with ``use_sim_time`` on the bridge's ``/clock``; with the
default closed-loop reflex the robot must stand again (the recovery test of
``hip_reflex.eval.recovery`` on the ground truth) and the reflex must have
done what it is specified to do.
"""

import pytest
import rclpy
from test_e2e_checks import check_closed_loop
from test_e2e_harness import run_episode, TABLE_HEADER

pytestmark = [pytest.mark.ros, pytest.mark.sim]


@pytest.fixture(scope='module', autouse=True)
def ros():
    pytest.importorskip('pybullet')
    rclpy.init()
    yield
    rclpy.shutdown()


def test_small_push_is_recovered_on_sim_time(capsys):
    episode = run_episode('small', duration=3.0, use_sim_time=True)
    with capsys.disabled():
        print(f'\n{TABLE_HEADER}\n{episode.row()}')
    check_closed_loop(episode)
    s0 = episode.disturbances[0]['S0 [m/s]']
    assert 0.0 < s0 <= 0.15 * episode.config.shared.lipfm.phi
    assert episode.recovered, episode.row()
    # use_sim_time: the reflex's clock is the bridge's /clock, not the wall clock.
    assert episode.reset_stamp < episode.clock_now < episode.truth[-1][0] + 1.0
