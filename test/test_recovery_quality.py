"""
Recovery quality on the simulated SEA biped without ROS, in the user's protocol.

Standing 3 s under the controller, then pushed (an impulse), sensor noise
seeds 0-2 (:func:`hip_reflex.eval.evaluation.run_episode`); recovery from the
ground truth.  The closed-loop reflex against the tuned LQR on an STB, an
ATB (trunk) and a UTB push, and the torque steps of each recovery
(:mod:`hip_reflex.eval.torque_quality`).  Simulated time only: no timing
assertions on the machine.
"""

import math

from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.torque_quality import planned_switches, torque_quality
import numpy as np
import pytest

pytest.importorskip('pybullet')

STAND = 3.0  # [s]
SEEDS = (0, 1, 2)
#: (x_dot [m/s], theta_dot [rad/s]) of the impulse; ATB: 0.4 of the model's trunk limit.
PUSHES = {'STB': (0.2, 0.0), 'ATB': (0.0, 1.083), 'UTB': (0.2, 0.5)}
#: Largest median recovery time of the reflex as a fraction of the LQR's (measured
#: docs/control.md: 0.78, 0.68, 0.74 on these seeds; the ATB push took 1.19x before
#: the settled hand-over).
RATIO = {'STB': 0.85, 'ATB': 0.85, 'UTB': 0.85}


@pytest.fixture(scope='module')
def episodes():
    from sim_bridge.plant import BipedPlant
    out = {}
    with BipedPlant() as plant:
        for controller in ('closed_loop', 'lqr'):
            config = controller_config(controller)
            for name, push in PUSHES.items():
                out[(controller, name)] = [
                    run_episode(config, Push(), duration=STAND + 4.0, seed=seed, plant=plant,
                                record=False, stop_on_recovery=0.5,
                                second_push=(STAND, push[0], push[1]))
                    for seed in SEEDS]
    return out


def _time(r):
    return math.inf if r.recovery_time is None else r.recovery_time - STAND


@pytest.mark.parametrize('name', sorted(PUSHES))
def test_the_reflex_recovers_faster_than_the_tuned_lqr(episodes, name):
    reflex = [_time(r) for r in episodes[('closed_loop', name)]]
    lqr = [_time(r) for r in episodes[('lqr', name)]]
    assert all(math.isfinite(t) for t in reflex + lqr), (reflex, lqr)
    assert np.median(reflex) <= RATIO[name] * np.median(lqr), (reflex, lqr)


@pytest.mark.parametrize('name', sorted(PUSHES))
def test_each_recovery_has_at_most_its_planned_switches_plus_two_torque_steps(episodes, name):
    advance = controller_config('closed_loop').closed_loop.switch_advance
    for r in episodes[('closed_loop', name)]:
        end = r.recovery_time if r.recovery_time is not None else r.time[-1]
        q = torque_quality(r.time, r.tau, STAND - 1e-9, end,
                           planned_switches(r.info['primitives'], advance))
        assert q.switches >= 3  # the push's bang-bang-bang at least
        assert q.steps <= q.switches + 2 and q.unplanned <= 2, q
