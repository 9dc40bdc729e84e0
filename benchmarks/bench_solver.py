"""
Benchmark the primitive solver: per-call latency and batch throughput.

Draws UTB states (seeded) over the recoverable region of the simulated biped
(docs/simulation.md: m = 21.8 kg, z0 = 0.4 m, J = 1.6 kg m^2, tau_max =
20 N m), times ``solve_primitive(state, params, kind='UTB')`` one call at a
time (median and p99 in microseconds, after a warm-up) and
``solve_primitives_batch`` on an (N, 4) array (states per second, median of
repeats), and prints the CPU model.  Targets: UTB median <= 50 us,
p99 <= 200 us, batch >= 500,000 states/s.

Usage::

    python benchmarks/bench_solver.py [--calls 20000] [--batch 200000] [--json PATH]
"""

import argparse
import json
import os
from pathlib import Path
import statistics
import sys
import time

from machine import cpu_model
import numpy as np


try:
    import hip_reflex  # noqa: F401
except ImportError:  # run from a source checkout without the install sourced
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hip_reflex import (LipfmParams, LipfmState, solve_primitive,  # noqa: E402,I100
                        solve_primitives_batch, UnrecoverableDisturbance)

PARAMS = LipfmParams(mass=21.8, com_height=0.4, inertia=1.6, tau_max=20.0, gravity=9.81)


def utb_states(n, rng):
    """Draw ``n`` UTB states: |S0| < 0.9 Phi, |theta| < 0.4 rad, |theta_dot| < 2 rad/s."""
    x = rng.uniform(-0.03, 0.03, n)
    s0 = rng.uniform(-0.9, 0.9, n) * PARAMS.phi
    theta = rng.uniform(-0.4, 0.4, n)
    theta_dot = rng.uniform(-2.0, 2.0, n)
    return np.column_stack([x, s0 - PARAMS.omega * x, theta, theta_dot])


def time_calls(states):
    """Time one solve_primitive call per state [us]; returns (times, refused count)."""
    objs = [LipfmState(*row) for row in states.tolist()]
    for state in objs[:500]:  # warm-up
        try:
            solve_primitive(state, PARAMS, kind='UTB')
        except UnrecoverableDisturbance:
            pass
    times, refused = [], 0
    clock = time.perf_counter_ns
    for state in objs:
        start = clock()
        try:
            solve_primitive(state, PARAMS, kind='UTB')
        except UnrecoverableDisturbance:
            refused += 1
        times.append((clock() - start) / 1000.0)
    return times, refused


def time_batch(states, repeats):
    """Return the median batch throughput [states/s] over ``repeats`` runs."""
    solve_primitives_batch(states[:1000], PARAMS)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        solve_primitives_batch(states, PARAMS)
        rates.append(states.shape[0] / (time.perf_counter() - start))
    return statistics.median(rates), max(rates)


def main(argv=None):
    """Run the benchmark, print the figures and optionally write them as JSON."""
    parser = argparse.ArgumentParser(description='solve_primitive benchmark')
    parser.add_argument('--calls', type=int, default=20000, help='single calls to time')
    parser.add_argument('--batch', type=int, default=200000, help='states per batch call')
    parser.add_argument('--repeats', type=int, default=7, help='batch repeats')
    parser.add_argument('--seed', type=int, default=20260101)
    parser.add_argument('--json', type=Path, help='write the results here')
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    times, refused = time_calls(utb_states(args.calls, rng))
    times_sorted = np.sort(times)
    median = float(np.median(times_sorted))
    p99 = float(np.percentile(times_sorted, 99))
    rate, best = time_batch(utb_states(args.batch, rng), args.repeats)
    result = {
        'title': 'Primitive solver (hip_reflex.planning.solver / hip_reflex.planning.batch)',
        'command': 'python benchmarks/bench_solver.py' + (f' --calls {args.calls}'
                                                          f' --batch {args.batch}'),
        'cpu': cpu_model(),
        'cores': os.cpu_count(),
        'load_average_1min': os.getloadavg()[0],
        'utb_calls': args.calls,
        'utb_refused': refused,
        'utb_median_us': median,
        'utb_p90_us': float(np.percentile(times_sorted, 90)),
        'utb_p99_us': p99,
        'utb_max_us': float(times_sorted[-1]),
        'batch_states': args.batch,
        'batch_states_per_s_median': rate,
        'batch_states_per_s_best': best,
        'targets': 'UTB median <= 50 us, p99 <= 200 us; batch >= 500000 states/s',
        'notes': ('UTB states: |S0| < 0.9 Phi, |theta| < 0.4 rad, |theta_dot| < 2 rad/s, '
                  '|x| < 0.03 m (seeded); refused = beyond the default duration bound. '
                  'The machine is shared: compare with load_average_1min.'),
    }
    load = result['load_average_1min']
    print(f'CPU: {result["cpu"]} ({result["cores"]} cores, load {load:.2f})')
    print(f'solve_primitive UTB: median {median:.1f} us, p99 {p99:.1f} us, '
          f'max {result["utb_max_us"]:.1f} us over {args.calls} calls ({refused} refused)')
    print(f'solve_primitives_batch: {rate:,.0f} states/s median, {best:,.0f} best '
          f'({args.batch} states x {args.repeats})')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
