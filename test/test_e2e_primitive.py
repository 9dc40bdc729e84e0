"""
End to end: the paper's scenarios through the graph with primitive + LQR.

``sim_bridge`` (lockstep, SEA actuators) and ``reflex_node`` run in this
process over DDS (``test_e2e_harness``).  The test asserts what the reflex is
specified to do (``test_e2e_checks.check_reflex``) and prints the outcome
(recovered or fell, recovery time from the ground truth).  The larger paper
pushes with the open-loop primitive may fall (DESIGN.md 5.1): that is
reported, not asserted; closing the loop is the next issue.
"""

import pytest
import rclpy
from test_e2e_checks import check_reflex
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
def test_paper_scenario_with_primitive(scenario, capsys):
    episode = run_episode(scenario, primitive_enabled=True, duration=DURATION[scenario])
    with capsys.disabled():
        print(f'\n{TABLE_HEADER}\n{episode.row()}')
    check_reflex(episode)
