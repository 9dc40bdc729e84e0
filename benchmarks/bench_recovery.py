"""
Recovery time and torque smoothness per push and controller on the SEA biped.

Two tables from the no-ROS episode (:func:`hip_reflex.eval.evaluation.run_episode`:
plant, estimator, detector, commander at 1 kHz) over ``--seeds`` seeds of
small sensor noise, recovery from the ground truth (:mod:`hip_reflex.eval.recovery`):

``results``
    Each controller (closed-loop reflex, re-planning, open-loop primitive,
    Pratt's single bang, tuned LQR) on the paper's scenarios: median and
    worst recovery time, falls, and the ratio to the tuned LQR.
``sweep``
    The user's pushes, STB (through the CoM), ATB (on the trunk, ``S0 = 0``)
    and UTB (both, ``x_dot : theta_dot = 0.4 : 1``), at ``--fractions`` of
    the model's capture limit under the pitch limit (``|S0| < Phi`` and
    ``theta_max``; :func:`hip_reflex.eval.sweep_margin.model_limit`), for the reflex
    and the tuned LQR in the same run: median recovery times and their
    ratio; the model's ``T`` of the reflex's primitive from the push state
    (torque budget ``kappa tau_max``) and the ratio to it; the LQR's
    predicted time in the model (:mod:`hip_reflex.control.lqr_settling`);
    per recovery the torque steps (> 5 N m per tick,
    :mod:`hip_reflex.eval.torque_quality`), the planned switches of the
    followed primitives and the unplanned steps; the hip torque's total
    variation for both controllers.

The user's protocol: the robot stands for ``--stand`` seconds (3 by default)
under the controller and is then pushed while it runs (an impulse: the
scenario's velocity change; the paper scenarios' 5 mm CoM offset is no push
and is left out); the paper ATB scenario's trunk pitch is a state, not a push,
and stays the reset perturbation.  ``--stand 0`` puts the paper pushes at
reset (a cold start).  At most 2 worker processes, one plant each.

    PYTHONPATH=.:benchmarks .venv/bin/python benchmarks/bench_recovery.py \
        [--seeds 7] [--json out.json]
"""

import argparse
import json
import math

from hip_reflex.control.control_defaults import IDENTIFIED, THETA_MAX, TORQUE_HEADROOM
from hip_reflex.control.followers import FOLLOWERS
from hip_reflex.eval.evaluation import controller_config, PAPER_SCENARIOS, Push, run_episode
from hip_reflex.eval.recovery import RECOVERY
from hip_reflex.eval.sweep_engine import sweep_client
from hip_reflex.eval.sweep_margin import model_limit
from hip_reflex.eval.torque_quality import planned_switches, torque_quality
from hip_reflex.model.lipfm import LipfmParams, LipfmState
from hip_reflex.planning.time_optimal import least_recovery_time
from machine import cpu_model
import numpy as np


CONTROLLERS = ('closed_loop', 'replan', 'open_loop', 'pratt', 'lqr')
#: The sweep's pushes: direction ``(x_dot [m/s], theta_dot [rad/s])`` per unit size.
SWEEP_PUSHES = {'STB': (1.0, 0.0), 'ATB': (0.0, 1.0), 'UTB': (0.4, 1.0)}
FRACTIONS = (0.4, 0.6, 0.8)
DURATION = 4.0  # [s] after the push
HOLD = 0.5  # [s] recovered for this long ends the episode


def _episode(config, plant, seed, stand, push, paper=None):
    """One episode: ``(recovery time from the push or inf, TorqueQuality, fallen)``."""
    if paper is not None and not (stand > 0.0 and paper.pitch == 0.0 and paper.dx_dot != 0.0):
        r = run_episode(config, paper, duration=DURATION, seed=seed, plant=plant,
                        record=False, stop_on_recovery=HOLD)
        pushed_at = 0.0
    else:
        r = run_episode(config, Push(), duration=stand + DURATION, seed=seed, plant=plant,
                        record=False, stop_on_recovery=HOLD,
                        second_push=(stand, push[0], push[1]))
        pushed_at = stand
    t = math.inf if r.recovery_time is None else r.recovery_time - pushed_at
    end = r.time[-1] if r.recovery_time is None else r.recovery_time
    switches = planned_switches(r.info['primitives'], config.closed_loop.switch_advance)
    quality = torque_quality(r.time, r.tau, r.time[0] + pushed_at - 1e-9, end, switches)
    return t, quality, r.fallen


def _run(job):
    """Worker: ``(key, controller, seeds, stand, push (x_dot, theta_dot), paper or None)``."""
    key, controller, seeds, stand, push, paper = job
    from sim_bridge.plant import BipedPlant
    config = controller_config(controller)
    with BipedPlant() as plant:
        runs = [_episode(config, plant, seed, stand, push, paper) for seed in seeds]
    return key, runs


def _summary(runs, seeds):
    times = [t for t, _, _ in runs]
    q = [quality for _, quality, _ in runs]
    return {'median': float(np.median(times)), 'worst': float(np.max(times)), 'times': times,
            'falls': int(sum(f for _, _, f in runs)),
            'recovered': sum(math.isfinite(t) for t in times), 'seeds': len(seeds),
            'steps': int(np.median([x.steps for x in q])),
            'steps_max': int(max(x.steps for x in q)),
            'switches': int(np.median([x.switches for x in q])),
            'unplanned_max': int(max(x.unplanned for x in q)),
            'excess_max': int(max(x.steps - x.switches for x in q)),
            'tv': float(np.median([x.total_variation for x in q]))}


def model_times(state):
    """
    Return the model's ``T``, the LQR's predicted time and the least time [s] of a push.

    The closed-loop follower's own plan from ``state`` (budget ``kappa tau_max``
    within the pitch and friction limits, the deployed gain); the hand-over
    rule's prediction for the LQR (:attr:`lqr_time`, inf if not before ``T``);
    and the least time into the recovery box that any torque up to
    ``tau_max`` achieves within the pitch limit
    (:func:`hip_reflex.planning.time_optimal.least_recovery_time`).
    """
    config = controller_config('closed_loop')
    plan = LipfmParams(IDENTIFIED.mass, IDENTIFIED.com_height, IDENTIFIED.inertia,
                       IDENTIFIED.tau_max * TORQUE_HEADROOM, IDENTIFIED.gravity)
    follower = FOLLOWERS['closed_loop'].make(IDENTIFIED, plan, config.lqr_gain, config, None)
    cfg = follower._cfg
    primitive, _ = follower.begin(0.0, LipfmState(*state), None)
    from hip_reflex.control.lqr_settling import lqr_settling_time
    lqr = lqr_settling_time(state, IDENTIFIED, config.lqr_gain,
                            (cfg.handover_s, cfg.handover_theta, cfg.handover_theta_dot))
    least = least_recovery_time(state, IDENTIFIED, RECOVERY, theta_max=THETA_MAX)
    return primitive.T, lqr, least


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=7)
    parser.add_argument('--first-seed', type=int, default=0,
                        help='seeds first-seed ... first-seed + seeds - 1')
    parser.add_argument('--controllers', default=','.join(CONTROLLERS))
    parser.add_argument('--fractions', default=','.join(str(f) for f in FRACTIONS),
                        help='push sizes of the sweep, fractions of the model limit')
    parser.add_argument('--no-sweep', action='store_true', help='the paper table only')
    parser.add_argument('--stand', type=float, default=3.0,
                        help='standing time before the push [s]; 0: paper pushes at reset')
    parser.add_argument('--workers', type=int, default=2,
                        help='worker processes of the local Dask cluster')
    parser.add_argument('--address', default=None, help='a running Dask scheduler instead')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    controllers = args.controllers.split(',')
    jobs = [(('paper', c, name), c, seeds, args.stand, (s.dx_dot, s.dtheta_dot), s)
            for c in controllers for name, s in PAPER_SCENARIOS.items()]
    pushes = {}
    if not args.no_sweep:
        for name, direction in SWEEP_PUSHES.items():
            limit = model_limit(direction)
            for fraction in (float(f) for f in args.fractions.split(',')):
                pushes[(name, fraction)] = (fraction * limit * direction[0],
                                            fraction * limit * direction[1])
        jobs += [(('sweep', c) + key, c, seeds, args.stand, push, None)
                 for key, push in pushes.items() for c in ('closed_loop', 'lqr')]
    with sweep_client(workers=max(1, args.workers), address=args.address) as client:
        done = dict(client.gather(client.map(_run, jobs, pure=False)))
    results = {key[1:]: _summary(runs, seeds) for key, runs in done.items()
               if key[0] == 'paper'}
    print(f'CPU: {cpu_model()}; seeds {seeds[0]}..{seeds[-1]} of sensor noise, SEA actuators; '
          f'stand {args.stand} s, then pushed')
    print(f'{"controller":12s} {"scenario":8s} {"median [s]":>10s} {"worst [s]":>9s} '
          f'{"recovered":>9s} {"falls":>5s} {"/ LQR":>6s} {"steps":>5s} {"TV [N m]":>8s}')
    rows = []
    for c in controllers:
        for name in PAPER_SCENARIOS:
            r = results[(c, name)]
            lqr = results.get(('lqr', name))
            ratio = (r['median'] / lqr['median'] if lqr and math.isfinite(lqr['median'])
                     else math.nan)
            print(f'{c:12s} {name:8s} {r["median"]:10.3f} {r["worst"]:9.3f} '
                  f'{r["recovered"]:6d}/{args.seeds:<2d} {r["falls"]:5d} {ratio:6.2f} '
                  f'{r["steps"]:5d} {r["tv"]:8.0f}')
            rows.append({'controller': c, 'scenario': name, 'median': r['median'],
                         'worst': r['worst'], 'ratio_lqr': ratio, 'recovered': r['recovered'],
                         'falls': r['falls'], 'steps': r['steps'], 'tv': r['tv']})
    sweep = []
    if pushes:
        print(f'\n{"push":4s} {"frac":>4s} {"x_dot0":>6s} {"th_dot0":>7s} {"T [s]":>6s} '
              f'{"LQRmod":>6s} {"least":>6s} {"reflex":>6s} {"LQR":>6s} {"/LQR":>5s} {"/T":>5s} '
              f'{"/least":>6s} '
              f'{"steps":>5s} {"sw":>3s} {"unpl":>4s} {"TV":>6s} {"TV LQR":>6s} {"rec":>5s}')
    for (name, fraction), push in pushes.items():
        reflex = _summary(done[('sweep', 'closed_loop', name, fraction)], seeds)
        lqr = _summary(done[('sweep', 'lqr', name, fraction)], seeds)
        t_model, lqr_model, least = model_times((0.0, push[0], 0.0, push[1]))
        row = {'push': name, 'fraction': fraction, 'x_dot0': push[0], 'theta_dot0': push[1],
               'T_model': t_model, 'lqr_model': lqr_model, 'least': least,
               'reflex': reflex['median'],
               'reflex_worst': reflex['worst'], 'lqr': lqr['median'],
               'reflex/lqr': reflex['median'] / lqr['median'],
               'reflex/T': reflex['median'] / t_model,
               'reflex/least': reflex['median'] / least, 'steps': reflex['steps'],
               'steps_max': reflex['steps_max'], 'switches': reflex['switches'],
               'excess_max': reflex['excess_max'], 'unplanned_max': reflex['unplanned_max'],
               'tv_reflex': reflex['tv'], 'tv_lqr': lqr['tv'], 'lqr_steps': lqr['steps'],
               'recovered': f'{reflex["recovered"]}/{lqr["recovered"]} of {len(seeds)}'}
        sweep.append(row)
        print(f'{name:4s} {fraction:4.2f} {push[0]:6.3f} {push[1]:7.3f} {t_model:6.3f} '
              f'{lqr_model:6.3f} {least:6.3f} {row["reflex"]:6.3f} {row["lqr"]:6.3f} '
              f'{row["reflex/lqr"]:5.2f} {row["reflex/T"]:5.2f} {row["reflex/least"]:6.2f} '
              f'{row["steps"]:5d} '
              f'{row["switches"]:3d} {row["unplanned_max"]:4d} {row["tv_reflex"]:6.0f} '
              f'{row["tv_lqr"]:6.0f} {row["recovered"]:>5s}')
    if args.json:
        out = {'title': 'Recovery time and torque smoothness per push (standing, then pushed)',
               'command': 'PYTHONPATH=.:benchmarks .venv/bin/python benchmarks/bench_recovery.py'
                          f' --seeds {args.seeds}',
               'cpu': cpu_model(), 'seeds': args.seeds, 'first_seed': args.first_seed,
               'stand_s': args.stand, 'results': rows, 'sweep': sweep,
               'notes': "Medians over the seeds. T: the model duration of the reflex's first "
                        'primitive from the push state (kappa tau_max); LQR model: the '
                        "saturated LQR's time into the hand-over box in the model. least: "
                        'the least time into the recovery box with any torque up to tau_max '
                        'within the pitch limit, in the model (a linear programme). steps: '
                        'torque steps > 5 N m per 1 ms tick from the push to the recovery '
                        '(a run of one sign is one step); sw: planned switches of the '
                        'primitives followed; excess_max: worst steps - switches (target <= '
                        '2); TV: total variation of the hip torque in the same window.'}
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)


if __name__ == '__main__':
    main()
