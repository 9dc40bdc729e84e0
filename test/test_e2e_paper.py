"""
End to end: the paper's scenarios through the graph, three controllers.

``sim_bridge`` (lockstep, SEA actuators) and ``reflex_node`` run over DDS
(``test_e2e_harness``).  Every paper push (STB, ATB pitch 0.75 rad, UTB) must
be recovered by the default closed-loop reflex (``controller: closed_loop``),
and on the UTB push it must recover faster than the tuned LQR alone (no-ROS,
docs/control.md: 1.80 s vs 2.61 s).  The baselines run too and
are reported in the printed table: the paper's open-loop primitive + LQR
(``controller: open_loop``; it may fall, docs/reproduction.md: reported, not
asserted) and the LQR alone (``controller: lqr``).  For every run the checks
of what the reflex must do (``test_e2e_checks``) are asserted.

Each episode costs about its simulated time in wall time (lockstep), so each
(scenario, controller) pair runs once per session (``episodes`` cache).
"""

import pytest
import rclpy
from test_e2e_checks import check_closed_loop, check_lqr_alone, check_reflex
from test_e2e_harness import run_episode, TABLE_HEADER

pytestmark = [pytest.mark.ros, pytest.mark.sim]
#: Simulated seconds after the push: the LQR alone settles on the UTB push after
#: 2.61 s, the open-loop primitive on the ATB push after 2.39 s, and each must then
#: stay settled for 0.5 s (hip_reflex.eval.recovery).
DURATION = {'STB': 3.0, 'ATB': 3.5, 'UTB': 3.5}
CHECKS = {'closed_loop': check_closed_loop, 'open_loop': check_reflex, 'lqr': check_lqr_alone}


@pytest.fixture(scope='module', autouse=True)
def ros():
    pytest.importorskip('pybullet')
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture(scope='module')
def episodes():
    """Return ``get(scenario, controller)``: each episode run once, then cached."""
    cache = {}

    def get(scenario, controller):
        key = (scenario, controller)
        if key not in cache:
            cache[key] = run_episode(scenario, controller, duration=DURATION[scenario])
        return cache[key]
    return get


@pytest.mark.parametrize('controller', ['closed_loop', 'open_loop', 'lqr'])
@pytest.mark.parametrize('scenario', ['STB', 'ATB', 'UTB'])
def test_paper_scenario(scenario, controller, episodes, capsys):
    episode = episodes(scenario, controller)
    with capsys.disabled():
        print(f'\n{TABLE_HEADER}\n{episode.row()}')
    CHECKS[controller](episode)
    if controller == 'closed_loop':
        assert episode.recovered, episode.row()


def test_closed_loop_recovers_the_utb_push_faster_than_the_lqr_alone(episodes, capsys):
    closed, lqr = episodes('UTB', 'closed_loop'), episodes('UTB', 'lqr')
    with capsys.disabled():
        print(f'\n{TABLE_HEADER}\n{closed.row()}\n{lqr.row()}')
    assert closed.recovered and lqr.recovered, (closed.row(), lqr.row())
    assert closed.recovery_time < lqr.recovery_time, (closed.row(), lqr.row())
