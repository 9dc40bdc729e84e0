"""
``sweep size``: the model limit and its inverse, and the simulated limits per direction.

The model side is checked against :func:`hip_reflex.planning.solver.solve_primitive`'s
limit (``|S0| < Phi`` with the pitch limit); the simulated side against
episodes of :func:`hip_reflex.eval.evaluation.run_episode` run here.
"""

import json

from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.sweep_cli import main
from hip_reflex.eval.sweep_engine import SweepError
from hip_reflex.eval.sweep_margin import model_limit
from hip_reflex.eval.sweep_size import robot_model_of, sized_config, tau_max_for
from hip_reflex.planning.solver import solve_primitive
import pytest


def _params(sim):
    return robot_model_of(sim).lipfm_params()


def test_tau_max_scales_both_hips_and_bad_keys_are_refused():
    sim = sized_config(tau_max=30.0)
    assert sim.hip_torque_limit_total == pytest.approx(30.0)
    assert _params(sim).tau_max == pytest.approx(30.0)
    heavy = sized_config(changes={'robot.trunk_mass': 30.0})
    assert heavy.trunk_mass == 30.0
    with pytest.raises(SweepError, match='robot.trunk_weight'):
        sized_config(changes={'robot.trunk_weight': 30.0})
    with pytest.raises(SweepError, match='tau_max'):
        sized_config(tau_max=-1.0)


def test_the_model_limit_is_the_solver_edge_below_phi_and_shrinks_with_mass():
    sim = sized_config()
    params = _params(sim)
    limit = model_limit('x_dot', params)
    assert 0.0 < limit < params.phi
    solve_primitive((0.0, limit * (1 - 1e-6), 0.0, 0.0), params, theta_max=1.25)
    with pytest.raises(UnrecoverableDisturbance):
        solve_primitive((0.0, limit * (1 + 1e-6), 0.0, 0.0), params, theta_max=1.25)
    assert model_limit('x_dot', params, sign=-1.0) == pytest.approx(limit, rel=1e-6)
    heavy = _params(sized_config(changes={'robot.trunk_mass': 30.0}))
    assert model_limit('x_dot', heavy) < limit


def test_tau_max_for_inverts_the_model_limit():
    sim = sized_config()
    for tau in (14.0, 20.0, 31.0):
        target = model_limit('x_dot', _params(sized_config(sim, tau_max=tau)))
        assert tau_max_for('x_dot', target, sim) == pytest.approx(tau, rel=1e-4)
    trunk = model_limit('theta_dot', _params(sized_config(sim, tau_max=25.0)))
    assert tau_max_for('theta_dot', trunk, sim) == pytest.approx(25.0, rel=1e-4)
    with pytest.raises(SweepError, match='target'):
        tau_max_for('x_dot', 0.0, sim)
    # The pitch limit caps a trunk push whatever the torque: the limit peaks below 3 rad/s.
    peak = max(model_limit('theta_dot', _params(sized_config(sim, tau_max=t)))
               for t in (20.0, 40.0, 80.0, 160.0))
    assert peak < 3.0
    with pytest.raises(SweepError, match='peaks near'):
        tau_max_for('theta_dot', 3.0, sim)


def test_sweep_size_agrees_with_the_model_and_with_episodes(tmp_path):
    out = tmp_path / 'size'
    assert main(['size', '--workers', '2', '--iterations', '3', '--target-x-dot', '0.3',
                 '--out', str(out), '--no-progress']) == 0
    summary = json.loads((out / 'summary.json').read_text())
    assert (out / 'size.png').stat().st_size > 0
    sim = sized_config()
    params = _params(sim)
    rows = {r['direction']: r for r in summary['table']}
    assert rows['x_dot+']['model_limit'] == pytest.approx(model_limit('x_dot', params))
    need = summary['tau_max_needed']['x_dot']['tau_max']
    assert model_limit('x_dot', _params(sized_config(sim, tau_max=need))) == pytest.approx(0.3)
    # The simulated limit of a push through the CoM: recovered at it, not one step above.
    largest, step = rows['x_dot+']['simulated'], rows['x_dot+']['bracket'] / 2 ** 3
    assert 0.0 < largest < params.phi
    config = controller_config('closed_loop', params=params)
    model = robot_model_of(sim)
    runs = {size: run_episode(config, Push(dx_dot=size), duration=4.0, params=params,
                              model=model, record=False, stop_on_recovery=0.5).recovered
            for size in (largest, largest + step)}
    assert runs == {largest: True, largest + step: False}
