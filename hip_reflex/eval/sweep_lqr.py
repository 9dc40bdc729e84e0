"""
Seeded random search of the LQR weights for a fair baseline, as a sweep.

Each candidate ``Q = diag(q_x, q_xd, q_th, q_thd)``, ``R = 1`` (only the
ratio matters) is one episode (:func:`lqr_episode`): ``controller='lqr'``,
saturated at tau_max, identified model, SEA plant, sensor noise seed 0, on
the paper's three scenarios; the score is the mean recovery time, infinite
if any scenario falls or does not recover within 4 s.  The nominal weights
of docs/simulation.md are candidate 0, ``--start`` an extra one, then
``samples`` drawn log-uniformly (:data:`RANGES`); a second stage draws
``refine`` candidates around the best of the first (log step 0.25, all at
once so that they run in parallel).  The best is TUNED_Q/TUNED_R in
hip_reflex/control/control_defaults.py (docs/control.md).
"""

import json
import math

from hip_reflex.control.control_defaults import IDENTIFIED, lqr_gain
from hip_reflex.eval.evaluation import controller_config, PAPER_SCENARIOS, run_episode
from hip_reflex.eval.sweep_margin import task_plant
import numpy as np

__all__ = ['RANGES', 'candidates', 'lqr_episode', 'run_lqr_search', 'score']

#: log10 ranges of (q_x, q_xd, q_th, q_thd) with R = 1.
RANGES = ((2.0, 5.5), (1.0, 4.0), (1.0, 4.0), (0.0, 3.0))
#: The nominal weights (R = 0.05 scaled to R = 1).
NOMINAL = (400.0 * 20.0, 10.0 * 20.0, 20.0 * 20.0, 2.0 * 20.0)


def score(q, r, plant, seed=0, duration=4.0):
    """Return ``(mean recovery time, per-scenario times)`` of the LQR ``(q, r)``."""
    gain = lqr_gain(IDENTIFIED, q, r)
    config = controller_config('lqr', lqr_gain=gain)
    times = {}
    for name, scenario in PAPER_SCENARIOS.items():
        result = run_episode(config, scenario, duration=duration, seed=seed, plant=plant,
                             record=False, stop_on_recovery=0.5)
        times[name] = result.recovery_time if result.recovery_time is not None else math.inf
        if math.isinf(times[name]):
            break
    total = (sum(times.values()) / len(PAPER_SCENARIOS) if len(times) == len(PAPER_SCENARIOS)
             else math.inf)
    return total, times


def lqr_episode(spec: dict) -> dict:
    """Score one candidate ``spec['q']``, ``spec['r']``: ``score`` [s] and ``times`` (JSON)."""
    with task_plant() as plant:
        total, times = score(tuple(spec['q']), spec['r'], plant)
    return {'score': total, 'times': json.dumps(times)}


def candidates(samples, seed, start=None):
    """Return the first stage's ``(q, r)``: the nominal, ``start``, ``samples`` drawn."""
    rng = np.random.default_rng([seed, 0])
    out = [(NOMINAL, 1.0)]
    if start:
        out.append((tuple(float(v) for v in start), 1.0))
    for _ in range(samples):
        out.append((tuple(float(10.0 ** rng.uniform(lo, hi)) for lo, hi in RANGES), 1.0))
    return out


def _specs(pairs, first, stage):
    return [{'episode': first + n, 'stage': stage, 'q': list(q), 'r': r}
            for n, (q, r) in enumerate(pairs)]


def run_lqr_search(client, directory, samples=40, refine=12, seed=0, start=None,
                   progress=True):
    """Run both stages as one sweep in ``directory``; return ``(SweepResult, summary)``."""
    from hip_reflex.eval.sweep_engine import run_sweep, SweepResult
    params = {'sweep': 'lqr', 'samples': samples, 'refine': refine, 'seed': seed,
              'start': None if start is None else list(start)}
    first = _specs(candidates(samples, seed, start), 0, 'search')
    one = run_sweep(client, lqr_episode, first, directory, params, progress=progress,
                    description='lqr search')
    best = min(one.records, key=lambda e: (e.get('score', math.inf), e['episode']))
    rng = np.random.default_rng([seed, 1])
    near = [(tuple(float(v * 10.0 ** rng.normal(0.0, 0.25)) for v in best['q']), 1.0)
            for _ in range(refine)]
    two = run_sweep(client, lqr_episode, _specs(near, len(first), 'refine'), directory, params,
                    progress=progress, description='lqr refine')
    records = one.records + two.records
    best = min(records, key=lambda e: (e.get('score', math.inf), e['episode']))
    result = SweepResult(records=records, computed=one.computed + two.computed,
                         skipped=one.skipped + two.skipped, errors=one.errors + two.errors,
                         wall_s=one.wall_s + two.wall_s)
    print(f'best: q={best["q"]} r={best["r"]} score={best.get("score")} '
          f'times={best.get("times")}')
    return result, {'sweep': 'lqr', 'parameters': params,
                    'best': {k: best.get(k) for k in ('episode', 'q', 'r', 'score', 'times')}}


def add_arguments(subs, common):
    """Add the ``lqr`` sub-command to ``subs`` (``common`` adds the shared options)."""
    sub = subs.add_parser('lqr', help='seeded random search of the LQR weights')
    common(sub)
    sub.add_argument('--samples', type=int, default=40, help='log-uniform candidates')
    sub.add_argument('--refine', type=int, default=12, help='candidates around the best')
    sub.add_argument('--start', type=lambda t: tuple(float(v) for v in t.split(',')),
                     default=None, help='extra candidate q_x,q_xd,q_th,q_thd (R = 1)')


def _command(args, client):
    return run_lqr_search(client, args.out, args.samples, args.refine, args.seed, args.start,
                          progress=not args.no_progress)


#: The sub-commands of this module: name -> function(args, client) -> (SweepResult, summary).
COMMANDS = {'lqr': _command}
