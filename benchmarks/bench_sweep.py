"""
Sweep engine: scaling from 1 to 2 workers, and the engine's overhead per episode.

On a local Dask cluster (:func:`hip_reflex.eval.sweep_engine.sweep_client`,
one thread per worker process), for 1 and 2 workers:

- the cluster's start-up time (processes spawned, ``hip_reflex`` imported on first use);
- *overhead*: a sweep of trivial episodes
  (:func:`hip_reflex.eval.sweep_engine.probe_episode`, microseconds of work
  each): submit, run, return, append to the store, per episode;
- *throughput*: a sweep of real Monte Carlo episodes (closed-loop reflex,
  every fault, half the fault-free limit, the same specs for both worker
  counts): episodes per second and the speed-up of 2 workers over 1.

Each sweep writes a fresh store in a temporary directory.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_sweep.py [--episodes 8] [--json out.json]
"""

import argparse
from functools import partial
import json
import os
import tempfile
import time

from hip_reflex.eval import sweep_montecarlo as mc
from hip_reflex.eval.faults import FaultConfig
from hip_reflex.eval.sweep_engine import probe_episode, run_sweep, sweep_client
from machine import cpu_model

#: Fault-free limit of the closed-loop reflex (docs/robustness.md) [m/s].
LIMIT = 0.2758


def measure(workers, probes, episodes):
    """Return one row of the table for ``workers`` worker processes."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        with sweep_client(workers) as client:
            started = time.perf_counter() - start
            # Warm the workers (first task imports hip_reflex there), then time the probes.
            run_sweep(client, probe_episode, [{'episode': i} for i in range(2 * workers)],
                      f'{tmp}/warm', {'sweep': 'warm'}, progress=False)
            probe = run_sweep(client, probe_episode, [{'episode': i} for i in range(probes)],
                              f'{tmp}/probe', {'sweep': 'probe'}, progress=False)
            specs = mc.montecarlo_specs(LIMIT, episodes, 0, (0.5,), ('closed_loop',))
            faults = FaultConfig()
            real = run_sweep(client, partial(mc.montecarlo_episode, faults=faults), specs,
                             f'{tmp}/mc', mc.parameters_of(LIMIT, episodes, 0, (0.5,),
                                                           ('closed_loop',), faults),
                             progress=False)
    cpu = sum(r['wall_s'] for r in real.records)
    return {'workers': workers, 'startup_s': started,
            'probe_episodes': probes, 'overhead_ms_per_episode': 1e3 * probe.wall_s / probes,
            'mc_episodes': episodes, 'mc_wall_s': real.wall_s,
            'mc_episodes_per_s': episodes / real.wall_s,
            'mc_mean_episode_s': cpu / episodes, 'errors': real.errors + probe.errors}


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--episodes', type=int, default=8, help='Monte Carlo episodes per run')
    parser.add_argument('--probes', type=int, default=400, help='trivial episodes per run')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    rows = [measure(w, args.probes, args.episodes) for w in (1, 2)]
    load_after = os.getloadavg()[0]
    speedup = rows[1]['mc_episodes_per_s'] / rows[0]['mc_episodes_per_s']
    for r in rows:
        print(f'{r["workers"]} workers: start-up {r["startup_s"]:.1f} s; overhead '
              f'{r["overhead_ms_per_episode"]:.2f} ms/episode; {r["mc_episodes"]} Monte Carlo '
              f'episodes in {r["mc_wall_s"]:.1f} s ({r["mc_episodes_per_s"]:.2f}/s, '
              f'{r["mc_mean_episode_s"]:.2f} s each)')
    print(f'speed-up of 2 workers over 1: {speedup:.2f} (1-min load average {load_before:.1f} '
          f'before, {load_after:.1f} after: other processes share the cores)')
    if args.json:
        out = {'title': 'Sweep engine: 1 vs 2 workers, overhead per episode',
               'command': 'PYTHONPATH=. .venv/bin/python benchmarks/bench_sweep.py',
               'cpu': cpu_model(), 'cores': os.cpu_count(), 'speedup_2_over_1': speedup,
               'load_average_1min_before': load_before, 'load_average_1min_after': load_after,
               'table': rows,
               'notes': 'Local Dask cluster, one thread per worker process. Overhead: trivial '
                        'episodes (submit, run, return, store append). Monte Carlo: closed-loop '
                        'reflex, every fault, x_dot0 = 0.5 x 0.2758 m/s.'}
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)


if __name__ == '__main__':
    main()
