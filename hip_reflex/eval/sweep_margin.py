"""
Capture margin: the largest push a controller recovers, in the model and in simulation.

*Model limit* (:func:`model_limit`): the largest push ``x_dot0`` (through the
CoM, ``S0 = x_dot0``) or trunk push ``theta_dot0`` for which
:func:`hip_reflex.planning.solver.solve_primitive` with the pitch limit
``theta_max`` succeeds (``|S0| < Phi`` and the primitive's peak pitch within
``theta_max``), by bisection on the solver.

*Simulation* (:func:`margin_episode`, one sweep episode): a bisection on the
push size with :func:`hip_reflex.eval.evaluation.run_episode` on the SEA (or
ideal-actuator) biped, no sensor noise, 4 s episodes ending 0.5 s after
recovery; it assumes the recovered set is an interval ``[0, limit]``.  One
plant per worker process and simulated robot, reset before every episode
(a reset plant plays an episode bit for bit as a new one does).
"""

import json
import math

from hip_reflex.control.control_defaults import IDENTIFIED, THETA_MAX
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.sweep_engine import SweepError
from hip_reflex.planning.solver import solve_primitive

__all__ = ['ACTUATORS', 'CONTROLLERS', 'PUSHES', 'bisect_largest', 'task_plant',
           'margin_episode', 'margin_rows', 'margin_specs', 'model_feasible', 'model_limit',
           'push_state']

CONTROLLERS = ('closed_loop', 'open_loop', 'lqr', 'pratt')
ACTUATORS = ('sea', 'ideal')
PUSHES = ('x_dot', 'theta_dot')
DURATION = 4.0  # [s]
HOLD = 0.5  # [s] recovered for this long ends the episode
#: Bisection steps of a search: (1/2)^7 < 1 % of the bracket.
ITERATIONS = 7
#: Bracket of the trunk-push search as a multiple of the model limit.
TRUNK_BRACKET = 1.5


def task_plant(sim_config=None):
    """
    Return a new plant of ``sim_config`` for one task (use it in a ``with`` block).

    One plant per task, not per worker: a task's episodes then replay the
    same plant history whichever worker runs it (resets may keep some
    PyBullet state, docs/control.md section 6), so results do not depend on
    the number of workers.
    """
    from sim_bridge.plant import BipedPlant
    return BipedPlant() if sim_config is None else BipedPlant(sim_config)


def bisect_largest(predicate, lo, hi, iterations):
    """
    Largest ``v`` in ``[lo, hi]`` with ``predicate(v)`` true, by bisection.

    Assumes ``predicate`` is true on ``[lo, limit]`` and false above; ``lo``
    is taken as true and never evaluated, ``hi`` never evaluated either.

    Parameters
    ----------
    predicate : callable float -> bool
        E.g. "the episode with this push recovered".
    lo, hi : float
        Bracket, ``lo < hi``.
    iterations : int
        Number of evaluations (the answer is within ``(hi - lo) / 2**iterations``
        below the true limit).

    Returns
    -------
    float
        The largest value found true (``lo`` if none was).

    """
    if not lo < hi:
        raise SweepError(f'need lo < hi, got lo={lo!r}, hi={hi!r}')
    if not (isinstance(iterations, int) and iterations >= 1):
        raise SweepError(f'iterations must be an int >= 1, got {iterations!r}')
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if predicate(mid):
            lo = mid
        else:
            hi = mid
    return lo


def push_state(push, size):
    """
    Perturbed LIPFM state ``(x, x_dot, theta, theta_dot)`` of a push of ``size``.

    ``push``: one of :data:`PUSHES`, or a direction ``(x_dot, theta_dot)``
    per unit size (a combined push, e.g. the UTB's ``(0.4, 1.0)``).
    """
    if isinstance(push, tuple) and len(push) == 2:
        return (0.0, size * push[0], 0.0, size * push[1])
    if push not in PUSHES:
        raise SweepError(f'push must be one of {PUSHES} or (x_dot, theta_dot), got {push!r}')
    return (0.0, size, 0.0, 0.0) if push == 'x_dot' else (0.0, 0.0, 0.0, size)


def model_feasible(push, size, params=IDENTIFIED, theta_max=THETA_MAX):
    """Return whether :func:`solve_primitive` with ``theta_max`` succeeds for the push."""
    try:
        solve_primitive(push_state(push, size), params, theta_max=theta_max)
    except UnrecoverableDisturbance:
        return False
    return True


def model_limit(push, params=IDENTIFIED, theta_max=THETA_MAX, rel_tol=1e-9, sign=1.0):
    """
    Largest push ``x_dot0`` [m/s] or ``theta_dot0`` [rad/s] the model recovers in ``theta_max``.

    Bisection on :func:`model_feasible` for pushes ``sign * v``, ``v >= 0``
    (``sign = -1``: the backward push; the limit is returned as a magnitude);
    the upper end of the bracket is ``Phi`` for ``x_dot`` (paper Eq. 13:
    ``|S0| < Phi``) and is doubled from 1 rad/s for ``theta_dot`` until
    infeasible.
    """
    if sign not in (1.0, -1.0):
        raise SweepError(f'sign must be 1.0 or -1.0, got {sign!r}')
    if push == 'x_dot':
        hi = params.phi
    else:
        hi = 1.0
        for _ in range(60):
            if not model_feasible(push, sign * hi, params, theta_max):
                break
            hi *= 2.0
        else:
            raise SweepError(f'no trunk push up to {hi:g} rad/s exceeds theta_max={theta_max!r}')
    iterations = max(1, math.ceil(-math.log2(rel_tol)))
    return bisect_largest(lambda v: model_feasible(push, sign * v, params, theta_max), 0.0, hi,
                          iterations)


def recovers(config, push, size, plant, params=IDENTIFIED, model=None):
    """Return whether one noise-free episode of the push of ``size`` recovers."""
    x, x_dot, theta, theta_dot = push_state(push, size)
    r = run_episode(config, Push(dx=x, dx_dot=x_dot, pitch=theta, dtheta_dot=theta_dot),
                    duration=DURATION, seed=None, plant=plant, record=False,
                    stop_on_recovery=HOLD, params=params, model=model)
    return bool(r.recovered)


def margin_episode(spec: dict) -> dict:
    """
    One bisection on the simulated biped (a spec of :func:`margin_specs`).

    Returns ``largest`` (the push found recovered) and ``trace`` (JSON of the
    ``[size, recovered]`` pairs tried).
    """
    from sim_bridge.config import SimConfig
    config = controller_config(spec['controller'])
    trace = []
    with task_plant(SimConfig(actuator_mode=spec['actuator'])) as plant:
        def predicate(size):
            ok = recovers(config, spec['push'], size, plant)
            trace.append([size, ok])
            return ok

        largest = bisect_largest(predicate, 0.0, spec['hi'], spec['iterations'])
    return {'largest': largest, 'trace': json.dumps(trace)}


def margin_specs(controllers, brackets, iterations):
    """Return one spec per controller, actuator and push: ``brackets[push]`` is the upper end."""
    for c in controllers:
        if c not in CONTROLLERS:
            raise SweepError(f'controller must be one of {CONTROLLERS}, got {c!r}')
    specs = []
    for c in controllers:
        for a in ACTUATORS:
            for p in PUSHES:
                specs.append({'episode': len(specs), 'controller': c, 'actuator': a, 'push': p,
                              'hi': brackets[p], 'iterations': iterations})
    return specs


def margin_rows(records, limits, phi, brackets, iterations):
    """
    Flat table rows (one per controller x actuator) from the search records.

    ``trunk_at_bracket``: every trunk-push episode recovered, so the limit is
    at least the bracket's end (``hi (1 - 2**-iterations)`` is returned then).
    """
    results = {(r['controller'], r['actuator'], r['push']): r.get('largest') for r in records}
    rows = []
    for controller in CONTROLLERS:
        for actuator in ACTUATORS:
            push = results.get((controller, actuator, 'x_dot'))
            trunk = results.get((controller, actuator, 'theta_dot'))
            if push is None or trunk is None:
                continue
            rows.append({
                'controller': controller, 'actuator': actuator,
                'x_dot0_max': push, 'S0/Phi': push / phi,
                'x_dot0/model': push / limits['x_dot'],
                'theta_dot0_max': trunk, 'theta_dot0/model': trunk / limits['theta_dot'],
                'trunk_at_bracket': bool(
                    trunk >= brackets['theta_dot'] * (1.0 - 2.0 ** -iterations) * (1 - 1e-12)),
            })
    return rows


def run_margin(client, directory, controllers=CONTROLLERS, iterations=ITERATIONS,
               progress=True):
    """Run the margin searches as a sweep; return ``(SweepResult, summary dict)``."""
    from hip_reflex.eval.sweep_engine import run_sweep
    phi = IDENTIFIED.phi
    limits = {push: model_limit(push) for push in PUSHES}
    brackets = {'x_dot': phi, 'theta_dot': TRUNK_BRACKET * limits['theta_dot']}
    specs = margin_specs(controllers, brackets, iterations)
    params = {'sweep': 'margin', 'controllers': list(controllers), 'iterations': iterations,
              'brackets': brackets, 'duration_s': DURATION, 'hold_s': HOLD}
    result = run_sweep(client, margin_episode, specs, directory, params, progress=progress,
                       description='margin')
    summary = {'sweep': 'margin', 'phi': phi, 'theta_max': THETA_MAX,
               'model_limit_x_dot0': limits['x_dot'],
               'model_limit_theta_dot0': limits['theta_dot'], 'brackets': brackets,
               'iterations': iterations,
               'table': margin_rows(result.records, limits, phi, brackets, iterations)}
    return result, summary


def add_arguments(subs, common):
    """Add the ``margin`` sub-command to ``subs`` (``common`` adds the shared options)."""
    sub = subs.add_parser('margin', help='largest recovered push per controller and actuator')
    common(sub)
    sub.add_argument('--controllers', type=lambda t: tuple(t.split(',')), default=CONTROLLERS,
                     help=f'comma-separated, of {CONTROLLERS}')
    sub.add_argument('--iterations', type=int, default=ITERATIONS,
                     help='bisection steps per search')


def _command(args, client):
    return run_margin(client, args.out, args.controllers, args.iterations,
                      progress=not args.no_progress)


#: The sub-commands of this module: name -> function(args, client) -> (SweepResult, summary).
COMMANDS = {'margin': _command}
