"""
Seeded random search of the LQR weights for a fair baseline.

Each candidate ``Q = diag(q_x, q_xd, q_th, q_thd)``, ``R = 1`` (only the
ratio matters) is drawn log-uniformly and run alone (``controller='lqr'``,
saturated at tau_max, identified model, SEA plant, sensor noise seed 0) on
the paper's three scenarios; the score is the mean recovery
time, infinite if any scenario falls or does not recover within 4 s.  The
nominal weights of docs/simulation.md are candidate 0.  Every candidate is
logged; the best is printed (it is TUNED_Q/TUNED_R in
hip_reflex/control/control_defaults.py, docs/control.md).

    PYTHONPATH=. .venv/bin/python benchmarks/search_lqr.py --samples 40 [--json out.json]
"""

import argparse
import json
import math
import platform
import time

from hip_reflex.control.control_defaults import IDENTIFIED, lqr_gain
from hip_reflex.eval.evaluation import controller_config, PAPER_SCENARIOS, run_episode
import numpy as np

#: log10 ranges of (q_x, q_xd, q_th, q_thd) with R = 1.
RANGES = ((2.0, 5.5), (1.0, 4.0), (1.0, 4.0), (0.0, 3.0))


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
    total = sum(times.values()) / len(PAPER_SCENARIOS) if len(times) == 3 else math.inf
    return total, times


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=40)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--refine', type=int, default=12,
                        help='local samples around the best (log step 0.25)')
    parser.add_argument('--start', default=None,
                        help='extra candidate q_x,q_xd,q_th,q_thd (R = 1), e.g. a previous best')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    from sim_bridge.plant import BipedPlant
    rng = np.random.default_rng(args.seed)
    candidates = [((400.0 * 20.0, 10.0 * 20.0, 20.0 * 20.0, 2.0 * 20.0), 1.0)]  # R = 0.05 nominal
    if args.start:
        candidates.append((tuple(float(v) for v in args.start.split(',')), 1.0))
    for _ in range(args.samples):
        q = tuple(float(10.0 ** rng.uniform(lo, hi)) for lo, hi in RANGES)
        candidates.append((q, 1.0))
    log = []
    start = time.time()
    with BipedPlant() as plant:
        def run(q, r):
            total, times = score(q, r, plant)
            log.append({'q': list(q), 'r': r, 'score': total, 'times': times})
            print(f'{len(log):3d} q={["%.3g" % v for v in q]} r={r:g} score={total:.3f} '
                  f'{ {k: round(v, 3) for k, v in times.items()} }', flush=True)
        for q, r in candidates:
            run(q, r)
        best = min(log, key=lambda e: e['score'])
        for _ in range(args.refine):
            q = tuple(float(v * 10.0 ** rng.normal(0.0, 0.25)) for v in best['q'])
            run(q, 1.0)
            best = min(log, key=lambda e: e['score'])
    print(f'best: q={best["q"]} r={best["r"]} score={best["score"]:.3f} times={best["times"]}')
    cpu = platform.processor() or platform.machine()
    print(f'{len(log)} candidates in {time.time() - start:.0f} s on {cpu}')
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump({'best': best, 'log': log, 'seed': args.seed}, handle, indent=1)


if __name__ == '__main__':
    main()
