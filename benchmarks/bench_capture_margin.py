"""
Capture margin per controller: the largest push each one recovers.

For each controller (closed-loop reflex, open-loop primitive, tuned LQR,
Pratt's single bang) on the simulated biped with SEA and with ideal hip
actuators, a bisection on the push size for the largest push that
:func:`hip_reflex.eval.evaluation.run_episode` reports recovered, for (a) a
push through the CoM ``x_dot0 > 0`` (reported as ``S0 / Phi``) and (b) a
pure trunk push ``theta_dot0 > 0`` [rad/s], each also as a fraction of the
model's limit under the pitch constraint.  The searches and the model limit
are :mod:`hip_reflex.eval.sweep_margin`, run as one sweep
(:mod:`hip_reflex.eval.sweep_engine`, a local Dask cluster; the same as
``sweep margin --out DIR``).

    PYTHONPATH=. .venv/bin/python benchmarks/bench_capture_margin.py [--quick] [--json out.json]
"""

import argparse
import json
from pathlib import Path
import tempfile

from hip_reflex.eval.sweep_engine import sweep_client
from hip_reflex.eval.sweep_margin import CONTROLLERS, ITERATIONS, run_margin, TRUNK_BRACKET
from machine import cpu_model

QUICK_ITERATIONS = 4


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help=f'{QUICK_ITERATIONS} bisection steps instead of {ITERATIONS}')
    parser.add_argument('--controllers', default=','.join(CONTROLLERS))
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--out', default=None, help='sweep directory (default: a temporary one)')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    iterations = QUICK_ITERATIONS if args.quick else ITERATIONS
    controllers = tuple(args.controllers.split(','))
    with tempfile.TemporaryDirectory() as tmp, sweep_client(args.workers) as client:
        result, s = run_margin(client, Path(args.out or tmp), controllers, iterations)
    phi, limits = s['phi'], {'x_dot': s['model_limit_x_dot0'],
                             'theta_dot': s['model_limit_theta_dot0']}
    print(f'CPU: {cpu_model()}; {args.workers} workers; {iterations} bisection steps per '
          f'search; no sensor noise; wall {result.wall_s:.1f} s; {result.errors} errors')
    print(f'Phi = {phi:.4f} m/s; model limits (theta_max = {s["theta_max"]} rad): '
          f'x_dot0 {limits["x_dot"]:.4f} m/s = {limits["x_dot"] / phi:.3f} Phi, '
          f'theta_dot0 {limits["theta_dot"]:.4f} rad/s; trunk bracket '
          f'{s["brackets"]["theta_dot"]:.3f} rad/s')
    for r in s['table']:
        flag = ' (>= bracket)' if r['trunk_at_bracket'] else ''
        print(f'{r["controller"]:12s} {r["actuator"]:8s} {r["x_dot0_max"]:12.4f} '
              f'{r["S0/Phi"]:7.3f} {r["x_dot0/model"]:7.3f} {r["theta_dot0_max"]:15.4f} '
              f'{r["theta_dot0/model"]:7.3f}{flag}')
    if args.json:
        command = ('PYTHONPATH=. .venv/bin/python benchmarks/bench_capture_margin.py'
                   + (' --quick' if args.quick else ''))
        out = {'title': 'Capture margin: largest recovered push per controller and actuator',
               'command': command, 'cpu': cpu_model(), 'workers': args.workers,
               'iterations': iterations, 'phi': phi, 'model_limit_x_dot0': limits['x_dot'],
               'model_limit_theta_dot0': limits['theta_dot'], 'theta_max': s['theta_max'],
               'wall_s': result.wall_s, 'table': s['table'],
               'notes': 'No sensor noise; one plant per search, reset per episode; '
                        'bisection from 0 to Phi (x_dot0) and to '
                        f'{TRUNK_BRACKET} x the model limit (theta_dot0).'}
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)


if __name__ == '__main__':
    main()
