"""
End to end: the paper's scenarios through the graph with the LQR alone.

The same episodes as ``test_e2e_primitive`` with ``primitive_generator``'s
``enabled`` false: pushes are still detected and classified, the LQR commands
every tick.  The outcome is printed (the paper's Fig. 13 comparison), not
asserted, except for what the reflex must do (``check_lqr_alone``).
"""

import pytest
import rclpy
from test_e2e_checks import check_lqr_alone
from test_e2e_harness import run_episode, TABLE_HEADER

pytestmark = [pytest.mark.ros, pytest.mark.sim]
#: Simulated seconds after the push (the ATB primitive + LQR settles after about 2.8 s).
DURATION = {'STB': 3.0, 'ATB': 4.0, 'UTB': 3.0}


@pytest.fixture(scope='module', autouse=True)
def ros():
    pytest.importorskip('pybullet')
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.mark.parametrize('scenario', ['STB', 'ATB', 'UTB'])
def test_paper_scenario_with_lqr_alone(scenario, capsys):
    episode = run_episode(scenario, primitive_enabled=False, duration=DURATION[scenario])
    with capsys.disabled():
        print(f'\n{TABLE_HEADER}\n{episode.row()}')
    check_lqr_alone(episode)
