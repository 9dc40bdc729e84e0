"""
How the robot comes to rest under an unmodelled payload, per controller and push.

The simulated trunk's mass and CoM differ from the controller's model
(:data:`PAYLOAD_CASES`: mass -20 % and +30 %, CoM 3 cm aft and fore, 5 cm up,
and all of +30 %, 3 cm fore, 5 cm up together); the controller is not told.
The user's protocol of ``bench_recovery.py``: the robot stands for ``--stand``
seconds, then the push (the paper's STB and UTB velocity changes and a trunk
push ``(0, 1.0)`` as impulses; the ATB scenario's trunk pitch at reset).  Per
episode (no-ROS runner, :func:`hip_reflex.eval.evaluation.run_episode`, one
seed of sensor noise) it prints the ground truth ``3 s`` after the push: the
trunk pitch and the CoM x from the feet, the largest ``|theta|`` and ``|x|``
of the last 0.5 s before that, whether the Commander classified the push
unrecoverable, and falls.

    PYTHONPATH=.:benchmarks .venv/bin/python benchmarks/bench_payload.py [--json out.json]
"""

import argparse
import json

from hip_reflex.control.payload import PayloadConfig
from hip_reflex.eval.evaluation import controller_config, PAPER_SCENARIOS, Push, run_episode
import numpy as np

#: Payload cases: name -> SimConfig changes (trunk mass [kg], CoM offset [m]).
PAYLOAD_CASES = {
    'nominal': {},
    'mass-20%': {'trunk_mass': 16.0},
    'mass+30%': {'trunk_mass': 26.0},
    'com-3cm': {'trunk_com_offset_x': -0.03},
    'com+3cm': {'trunk_com_offset_x': 0.03},
    'com_up5cm': {'trunk_com_offset_z': 0.05},
    'combined': {'trunk_mass': 26.0, 'trunk_com_offset_x': 0.03, 'trunk_com_offset_z': 0.05},
}

#: Pushes: name -> (delta_x_dot [m/s], delta_theta_dot [rad/s]) after standing, or a
#: reset Push (the ATB pitch).
PUSHES = {
    'STB': (PAPER_SCENARIOS['STB'].dx_dot, PAPER_SCENARIOS['STB'].dtheta_dot),
    'UTB': (PAPER_SCENARIOS['UTB'].dx_dot, PAPER_SCENARIOS['UTB'].dtheta_dot),
    'trunk': (0.0, 1.0),
    'ATB': PAPER_SCENARIOS['ATB'],
}

SETTLE = 3.0  # [s] after the push


def measure(config, push, plant, stand, seed=0):
    """Return the rest measures of one episode (dict)."""
    if isinstance(push, Push):
        pushed_at = 0.0
        r = run_episode(config, push, duration=SETTLE + 0.01, seed=seed, plant=plant)
    else:
        pushed_at = stand
        r = run_episode(config, Push(), duration=stand + SETTLE + 0.01, seed=seed, plant=plant,
                        second_push=(stand, push[0], push[1]))
    t, truth = r.time, r.truth
    after = t >= pushed_at
    modes = [m for m, a in zip(r.modes, after) if a]
    out = {'fallen': bool(r.fallen), 'unrecoverable': 'unrecoverable' in modes,
           'lean_before_push': float(truth[np.searchsorted(t, pushed_at) - 1, 2])
           if pushed_at > 0.0 else None}
    if r.fallen:
        return out
    k = np.searchsorted(t, pushed_at + SETTLE) - 1
    tail = (t > pushed_at + SETTLE - 0.5) & (t <= pushed_at + SETTLE)
    out.update(theta=float(truth[k, 2]), x=float(truth[k, 0]),
               max_abs_theta_tail=float(np.max(np.abs(truth[tail, 2]))),
               max_abs_x_tail=float(np.max(np.abs(truth[tail, 0]))))
    return out


def recovery(args, changes):
    """Print the median recovery time [s] per controller and paper push (nominal robot)."""
    from sim_bridge.plant import BipedPlant
    with BipedPlant() as plant:
        for controller in args.controllers.split(','):
            config = controller_config(controller, **changes)
            for name, scenario in PAPER_SCENARIOS.items():
                times = []
                for seed in range(args.recovery_seeds):
                    if scenario.pitch == 0.0:  # as bench_recovery.py: stand, then pushed
                        r = run_episode(config, Push(), duration=args.stand + 4.0, seed=seed,
                                        plant=plant, record=False, stop_on_recovery=0.5,
                                        second_push=(args.stand, scenario.dx_dot,
                                                     scenario.dtheta_dot))
                        pushed_at = args.stand
                    else:
                        r = run_episode(config, scenario, duration=4.0, seed=seed,
                                        plant=plant, record=False, stop_on_recovery=0.5)
                        pushed_at = 0.0
                    times.append(np.inf if r.recovery_time is None
                                 else r.recovery_time - pushed_at)
                print(f'{controller:11s} {name:4s} median {np.median(times):6.3f} s, '
                      f'worst {np.max(times):6.3f} s, falls-or-unrecovered '
                      f'{int(np.sum(~np.isfinite(times)))}/{len(times)}', flush=True)


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--controllers', default='closed_loop,lqr')
    parser.add_argument('--cases', default=','.join(PAYLOAD_CASES))
    parser.add_argument('--pushes', default=','.join(PUSHES))
    parser.add_argument('--stand', type=float, default=3.0)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--payload', choices=('on', 'off', 'default'), default='default',
                        help='the online payload estimate; default: as deployed')
    parser.add_argument('--bandwidth', type=float, default=None,
                        help="the observer's double pole -p [1/s]")
    parser.add_argument('--offset-bandwidth', type=float, default=None,
                        help="the CoM filter's offset bandwidth [1/s]")
    parser.add_argument('--inertia-ratio-error', type=float, default=None,
                        help="the CoM filter's relative uncertainty of J / (m z0) [-]")
    parser.add_argument('--no-rest-start', action='store_true')
    parser.add_argument('--recovery-seeds', type=int, default=0,
                        help='instead: recovery times [s] of the nominal robot in the '
                             'protocol of bench_recovery.py over this many seeds')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    from sim_bridge.config import SimConfig
    from sim_bridge.plant import BipedPlant
    changes = {}
    if args.payload != 'default':
        tuning = {'rest_start': not args.no_rest_start}
        if args.bandwidth is not None:
            tuning['bandwidth'] = args.bandwidth
        if args.offset_bandwidth is not None:
            tuning['offset_bandwidth'] = args.offset_bandwidth
        if args.inertia_ratio_error is not None:
            tuning['inertia_ratio_error'] = args.inertia_ratio_error
        changes['payload'] = PayloadConfig(enabled=args.payload == 'on', **tuning)
    if args.recovery_seeds:
        recovery(args, changes)
        return
    rows = []
    print(f'{"case":10s} {"controller":11s} {"push":5s} {"lean0":>7s} {"theta":>8s} {"x":>8s} '
          f'{"max|th|":>8s} {"max|x|":>7s} unrec fall')
    for case in args.cases.split(','):
        with BipedPlant(SimConfig(**PAYLOAD_CASES[case])) as plant:
            for controller in args.controllers.split(','):
                config = controller_config(controller, **changes)
                for name in args.pushes.split(','):
                    r = measure(config, PUSHES[name], plant, args.stand, args.seed)
                    rows.append(dict(case=case, controller=controller, push=name, **r))
                    lean = r['lean_before_push']
                    lean = f'{lean:7.4f}' if lean is not None else '      -'
                    if r['fallen']:
                        print(f'{case:10s} {controller:11s} {name:5s} {lean} {"fell":>8s}'
                              f'{"":36s} {r["unrecoverable"]!s:5s} yes', flush=True)
                        continue
                    print(f'{case:10s} {controller:11s} {name:5s} {lean} {r["theta"]:8.4f} '
                          f'{r["x"]:8.4f} {r["max_abs_theta_tail"]:8.4f} '
                          f'{r["max_abs_x_tail"]:7.4f} {r["unrecoverable"]!s:5s} no',
                          flush=True)
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump({'stand_s': args.stand, 'seed': args.seed,
                       'payload': str(changes.get('payload', 'default')),
                       'rows': rows}, handle, indent=1)


if __name__ == '__main__':
    main()
