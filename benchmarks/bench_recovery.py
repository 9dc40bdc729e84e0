"""
Recovery times of the paper's pushes per controller on the SEA biped.

For each controller (closed-loop reflex, re-planning, open-loop primitive,
Pratt's single bang, tuned LQR) and each of the paper's scenarios, runs the
no-ROS episode (:func:`hip_reflex.eval.evaluation.run_episode`: plant, estimator,
detector, commander at 1 kHz) over ``--seeds`` seeds of small sensor noise
and prints the median and worst recovery time (ground truth, hip_reflex.eval.recovery),
the falls, and the ratio to the tuned LQR.  ``--json PATH`` writes it all.

The user's protocol: the robot stands for ``--stand`` seconds (3 by default)
under the controller and is then pushed while it runs (the scenario's
velocity change as an impulse; its 5 mm CoM offset is no push and is left
out); the ATB scenario's trunk pitch is a state, not a push, and stays the
reset perturbation.  ``--stand 0`` puts every push at reset (a cold start).

    PYTHONPATH=. .venv/bin/python benchmarks/bench_recovery.py [--seeds 7] [--json out.json]
"""

import argparse
import json
import math

from hip_reflex.eval.evaluation import controller_config, PAPER_SCENARIOS, Push, run_episode
from machine import cpu_model
import numpy as np


CONTROLLERS = ('closed_loop', 'replan', 'open_loop', 'pratt', 'lqr')


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=7)
    parser.add_argument('--first-seed', type=int, default=0,
                        help='seeds first-seed ... first-seed + seeds - 1')
    parser.add_argument('--controllers', default=','.join(CONTROLLERS))
    parser.add_argument('--duration', type=float, default=4.0, help='after the push [s]')
    parser.add_argument('--stand', type=float, default=3.0,
                        help='standing time before the push [s]; 0: push at reset')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    from sim_bridge.plant import BipedPlant
    results = {}
    with BipedPlant() as plant:
        for controller in args.controllers.split(','):
            config = controller_config(controller)
            for name, scenario in PAPER_SCENARIOS.items():
                times, falls = [], 0
                running = args.stand > 0.0 and scenario.pitch == 0.0 and scenario.dx_dot != 0.0
                for seed in range(args.first_seed, args.first_seed + args.seeds):
                    if running:
                        r = run_episode(config, Push(),
                                        duration=args.stand + args.duration, seed=seed,
                                        plant=plant, record=False, stop_on_recovery=0.5,
                                        second_push=(args.stand, scenario.dx_dot,
                                                     scenario.dtheta_dot))
                        pushed_at = args.stand
                    else:
                        r = run_episode(config, scenario, duration=args.duration, seed=seed,
                                        plant=plant, record=False, stop_on_recovery=0.5)
                        pushed_at = 0.0
                    falls += r.fallen
                    times.append(math.inf if r.recovery_time is None
                                 else r.recovery_time - pushed_at)
                results[(controller, name)] = {
                    'median': float(np.median(times)), 'worst': float(np.max(times)),
                    'times': times, 'falls': falls, 'recovered': sum(math.isfinite(t)
                                                                     for t in times)}
    print(f'CPU: {cpu_model()}; seeds {args.first_seed}..{args.first_seed + args.seeds - 1} '
          f'of sensor noise, SEA actuators')
    print(f'{"controller":12s} {"scenario":8s} {"median [s]":>10s} {"worst [s]":>9s} '
          f'{"recovered":>9s} {"falls":>5s} {"/ LQR":>6s}')
    for (controller, name), r in results.items():
        lqr = results.get(('lqr', name))
        ratio = r['median'] / lqr['median'] if lqr and math.isfinite(lqr['median']) else math.nan
        print(f'{controller:12s} {name:8s} {r["median"]:10.3f} {r["worst"]:9.3f} '
              f'{r["recovered"]:6d}/{args.seeds:<2d} {r["falls"]:5d} {ratio:6.2f}')
    if args.json:
        out = {'cpu': cpu_model(), 'seeds': args.seeds, 'first_seed': args.first_seed,
               'stand_s': args.stand,
               'results': [dict(controller=c, scenario=s, **r) for (c, s), r in results.items()]}
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)


if __name__ == '__main__':
    main()
