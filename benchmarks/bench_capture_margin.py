"""
Capture margin per controller: the largest push each one recovers.

For each controller (closed-loop reflex, open-loop primitive, tuned LQR,
Pratt's single bang; :func:`hip_reflex.eval.evaluation.controller_config`) on the
simulated biped with SEA and with ideal hip actuators
(``SimConfig(actuator_mode='ideal')``), bisects on the push size for the
largest push that :func:`hip_reflex.eval.evaluation.run_episode` reports recovered
(recovery test on the ground truth, not fallen), for

(a) a push through the CoM, ``x_dot0 > 0`` (``x0 = 0``), reported as
    ``S0 / Phi`` (``S0 = x_dot0``, paper Eq. 6, 13);
(b) a pure trunk push ``theta_dot0 > 0``, reported in rad/s;

each also as a fraction of the model's limit under the pitch constraint: the
largest ``x_dot0``, resp. ``theta_dot0``, for which
:func:`hip_reflex.planning.solver.solve_primitive` with ``theta_max = 1.25`` rad
succeeds on ``control_defaults.IDENTIFIED`` (bisection on the solver).

No sensor noise (deterministic); one plant per search, reset before every
episode (``run_episode(plant=...)``); 4 s episodes ending early after 0.5 s
recovered; the bisection assumes the recovered set is an interval
``[0, limit]``.  At most 2 worker processes, one search per job.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_capture_margin.py [--quick] [--json out.json]
"""

import argparse
import json
import math
import multiprocessing
import time

from hip_reflex.control.control_defaults import IDENTIFIED, THETA_MAX
from hip_reflex.errors import UnrecoverableDisturbance
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.planning.solver import solve_primitive
from machine import cpu_model


CONTROLLERS = ('closed_loop', 'open_loop', 'lqr', 'pratt')
ACTUATORS = ('sea', 'ideal')
PUSHES = ('x_dot', 'theta_dot')
DURATION = 4.0  # [s]
HOLD = 0.5  # [s] recovered for this long ends the episode
#: Pitch limit of the model limit [rad] (the planner's; the plant falls at 1.4).
#: Bisection steps of a search: (1/2)^7 < 1 % of the bracket.
ITERATIONS = 7
QUICK_ITERATIONS = 4
#: Bracket of the trunk-push search as a multiple of the model limit.
TRUNK_BRACKET = 1.5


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
        raise ValueError(f'need lo < hi, got lo={lo!r}, hi={hi!r}')
    if not (isinstance(iterations, int) and iterations >= 1):
        raise ValueError(f'iterations must be an int >= 1, got {iterations!r}')
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if predicate(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _state(push, size):
    """
    Perturbed LIPFM state ``(x, x_dot, theta, theta_dot)`` of a push of ``size``.

    ``push``: one of :data:`PUSHES`, or a direction ``(x_dot, theta_dot)``
    per unit size (a combined push, e.g. the UTB's ``(0.4, 1.0)``).
    """
    if isinstance(push, tuple) and len(push) == 2:
        return (0.0, size * push[0], 0.0, size * push[1])
    if push not in PUSHES:
        raise ValueError(f'push must be one of {PUSHES} or (x_dot, theta_dot), got {push!r}')
    return (0.0, size, 0.0, 0.0) if push == 'x_dot' else (0.0, 0.0, 0.0, size)


def model_feasible(push, size, params=IDENTIFIED, theta_max=THETA_MAX):
    """Return whether :func:`solve_primitive` with ``theta_max`` succeeds for the push."""
    try:
        solve_primitive(_state(push, size), params, theta_max=theta_max)
    except UnrecoverableDisturbance:
        return False
    return True


def model_limit(push, params=IDENTIFIED, theta_max=THETA_MAX, rel_tol=1e-9):
    """
    Largest push ``x_dot0`` [m/s] or ``theta_dot0`` [rad/s] the model recovers in ``theta_max``.

    Bisection on :func:`model_feasible`; the upper end of the bracket is
    ``Phi`` for ``x_dot`` (paper Eq. 13: ``|S0| < Phi``) and is doubled from
    1 rad/s for ``theta_dot`` (and from 1 for a direction, :func:`_state`)
    until infeasible.
    """
    if push == 'x_dot':
        hi = params.phi
    else:
        hi = 1.0
        for _ in range(60):
            if not model_feasible(push, hi, params, theta_max):
                break
            hi *= 2.0
        else:
            raise ValueError(f'no trunk push up to {hi:g} rad/s exceeds theta_max={theta_max!r}')
    iterations = max(1, math.ceil(-math.log2(rel_tol)))
    return bisect_largest(lambda v: model_feasible(push, v, params, theta_max), 0.0, hi,
                          iterations)


def _search(job):
    """One bisection on the simulated biped: ``(controller, actuator, push, hi, iterations)``."""
    controller, actuator, push, hi, iterations = job
    from sim_bridge.config import SimConfig
    from sim_bridge.plant import BipedPlant
    config = controller_config(controller)
    episodes = []
    start = time.perf_counter()
    with BipedPlant(SimConfig(actuator_mode=actuator)) as plant:
        def recovered(size):
            x, x_dot, theta, theta_dot = _state(push, size)
            r = run_episode(config, Push(dx=x, dx_dot=x_dot, pitch=theta,
                                         dtheta_dot=theta_dot),
                            duration=DURATION, seed=None, plant=plant, record=False,
                            stop_on_recovery=HOLD)
            episodes.append((size, r.recovered))
            return r.recovered
        largest = bisect_largest(recovered, 0.0, hi, iterations)
    return controller, actuator, push, largest, episodes, time.perf_counter() - start


def rows_of(results, limits, phi, brackets, iterations):
    """
    Flat table rows (one per controller x actuator) from the search results.

    ``trunk_at_bracket``: every trunk-push episode recovered, so the limit is
    at least the bracket's end (``hi (1 - 2**-iterations)`` is returned then).
    """
    rows = []
    for controller in CONTROLLERS:
        for actuator in ACTUATORS:
            if (controller, actuator, 'x_dot') not in results:
                continue
            push = results[(controller, actuator, 'x_dot')]
            trunk = results[(controller, actuator, 'theta_dot')]
            rows.append({
                'controller': controller, 'actuator': actuator,
                'x_dot0_max': push, 'S0/Phi': push / phi,
                'x_dot0/model': push / limits['x_dot'],
                'theta_dot0_max': trunk, 'theta_dot0/model': trunk / limits['theta_dot'],
                'trunk_at_bracket': bool(
                    trunk >= brackets['theta_dot'] * (1.0 - 2.0 ** -iterations) * (1 - 1e-12)),
            })
    return rows


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help=f'{QUICK_ITERATIONS} bisection steps instead of {ITERATIONS}')
    parser.add_argument('--controllers', default=','.join(CONTROLLERS))
    parser.add_argument('--workers', type=int, default=2, help='at most 2')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    workers = max(1, min(2, args.workers))
    iterations = QUICK_ITERATIONS if args.quick else ITERATIONS
    controllers = args.controllers.split(',')
    for c in controllers:
        if c not in CONTROLLERS:
            raise ValueError(f'controller must be one of {CONTROLLERS}, got {c!r}')
    phi = IDENTIFIED.phi
    limits = {push: model_limit(push) for push in PUSHES}
    brackets = {'x_dot': phi, 'theta_dot': TRUNK_BRACKET * limits['theta_dot']}
    jobs = [(c, a, p, brackets[p], iterations)
            for c in controllers for a in ACTUATORS for p in PUSHES]
    start = time.perf_counter()
    results, episodes = {}, {}
    with multiprocessing.Pool(workers) as pool:
        for c, a, p, largest, runs, _ in pool.imap_unordered(_search, jobs):
            results[(c, a, p)] = largest
            episodes[(c, a, p)] = runs
    wall = time.perf_counter() - start
    rows = rows_of(results, limits, phi, brackets, iterations)
    print(f'CPU: {cpu_model()}; {workers} workers; {iterations} bisection steps per search; '
          f'no sensor noise; wall {wall:.1f} s')
    print(f'Phi = {phi:.4f} m/s; model limits (theta_max = {THETA_MAX} rad): '
          f'x_dot0 {limits["x_dot"]:.4f} m/s = {limits["x_dot"] / phi:.3f} Phi, '
          f'theta_dot0 {limits["theta_dot"]:.4f} rad/s; trunk bracket '
          f'{brackets["theta_dot"]:.3f} rad/s')
    print(f'{"controller":12s} {"actuator":8s} {"x_dot0 [m/s]":>12s} {"S0/Phi":>7s} '
          f'{"/model":>7s} {"th_dot0 [rad/s]":>15s} {"/model":>7s}')
    for r in rows:
        flag = ' (>= bracket)' if r['trunk_at_bracket'] else ''
        print(f'{r["controller"]:12s} {r["actuator"]:8s} {r["x_dot0_max"]:12.4f} '
              f'{r["S0/Phi"]:7.3f} {r["x_dot0/model"]:7.3f} {r["theta_dot0_max"]:15.4f} '
              f'{r["theta_dot0/model"]:7.3f}{flag}')
    if args.json:
        command = ('PYTHONPATH=. .venv/bin/python benchmarks/bench_capture_margin.py'
                   + (' --quick' if args.quick else ''))
        out = {'title': 'Capture margin: largest recovered push per controller and actuator',
               'command': command, 'cpu': cpu_model(), 'workers': workers,
               'iterations': iterations, 'phi': phi, 'model_limit_x_dot0': limits['x_dot'],
               'model_limit_theta_dot0': limits['theta_dot'], 'theta_max': THETA_MAX,
               'wall_s': wall, 'table': rows,
               'notes': 'No sensor noise; one plant per search, reset per episode; '
                        'bisection from 0 to Phi (x_dot0) and to '
                        f'{TRUNK_BRACKET} x the model limit (theta_dot0).'}
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)


if __name__ == '__main__':
    main()
