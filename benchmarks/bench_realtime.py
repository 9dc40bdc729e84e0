"""
Pushes recovered in the user's protocol: standing, then pushed, real time and lockstep.

For each push case and mode, one launch of the installed executables
(:func:`hip_reflex.eval.live_trial.run_session`: ``sim_bridge`` + ``reflex_node``
with the launch file's YAML, an observer subscribed to the ground truth and
the commands) and ``--trials`` pushes in a row: the robot stands 3 s, is
pushed while it runs (``/sim_bridge/impulse`` or a ``/push`` wrench), its
recovery is judged on the ground truth, and after a fall the observer resets
the simulator.  Reported per case: pushes recovered of those sent, falls,
median and p90 recovery time, and, over the session, the reflex's missed
periods and late ticks, the model-gate closes of the online identification
and the simulator's runaways; the median CPU share of ``reflex_node`` and
``sim_bridge`` from each push to the end of its record (during the pushes).
Each of ``--controllers`` (``primitive_generator.controller``) has its own
launches; with ``lqr`` among them, the ``ratios`` table gives each other
controller's median recovery time over the tuned LQR's, case by case and
mode by mode, both through the graph in the same run.

Cases: the paper's STB and UTB pushes and the trunk push of 1 rad/s as
impulses, the STB and trunk pushes as wrenches, and pushes of the STB, ATB
(trunk) and UTB kinds at ``--fraction`` of the closed-loop reflex's capture
limit: the through-CoM and trunk limits of ``bench_capture_margin`` (read
from docs/benchmarks.json) and, for the UTB direction of the paper's push,
a bisection here with the no-ROS runner (``hip_reflex.eval.evaluation``, the
same method).

Usage::

    python benchmarks/bench_realtime.py [--trials 20] [--modes realtime,lockstep]
        [--cases STB,UTB,...] [--controllers closed_loop,lqr] [--json out.json]
"""

import argparse
import json
import math
import os
from pathlib import Path
import statistics
import sys
import time

from machine import cpu_model

HERE = Path(__file__).resolve().parent
BENCHMARKS_JSON = HERE.parent / 'docs' / 'benchmarks.json'


def capture_limits():
    """Return the closed-loop (SEA) limits (x_dot0 [m/s], theta_dot0 [rad/s]) of the last run."""
    try:
        table = json.loads(BENCHMARKS_JSON.read_text())['results']['bench_capture_margin'][
            'table']
        row = next(r for r in table if r['controller'] == 'closed_loop'
                   and r['actuator'] == 'sea')
        return float(row['x_dot0_max']), float(row['theta_dot0_max'])
    except (OSError, KeyError, StopIteration, ValueError) as exc:
        raise SystemExit(f'bench_realtime needs the capture margins of bench_capture_margin '
                         f'in {BENCHMARKS_JSON} (run it first): {exc}')


def utb_limit(direction=(0.2, 0.5), iterations=7):
    """Return the largest scale s recovered for the push s * direction (no-ROS bisection)."""
    from hip_reflex.eval.evaluation import controller_config, Push, run_episode
    config = controller_config('closed_loop')

    def recovered(scale):
        result = run_episode(config, Push(dx_dot=scale * direction[0],
                                          dtheta_dot=scale * direction[1]),
                             duration=5.0, record=False, stop_on_recovery=0.5)
        return not result.fallen and result.recovery_time is not None
    low, high = 0.0, 3.0
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if recovered(mid) else (low, mid)
    return low


def cases(fraction: float):
    """Return ``{name: Push}`` of every case."""
    from hip_reflex.eval.live_trial import PAPER_PUSHES, Push
    x_limit, rate_limit = capture_limits()
    scale = utb_limit()
    return {
        **PAPER_PUSHES,
        f'STB {fraction:g} limit': Push('impulse', fraction * x_limit, 0.0),
        f'ATB {fraction:g} limit': Push('impulse', 0.0, fraction * rate_limit),
        f'UTB {fraction:g} limit': Push('impulse', fraction * scale * 0.2,
                                        fraction * scale * 0.5),
    }


def _median_cpu(results, process):
    """Median CPU share [% of a core] of ``process`` over the pushes (push to record end)."""
    shares = [r.cpu_percent[process] for r in results if process in r.cpu_percent]
    return round(statistics.median(shares), 1) if shares else None


def run_case(name, push, mode, trials, controller='closed_loop'):
    """Run one session of ``trials`` pushes; return its table row."""
    from hip_reflex.eval.live_trial import run_session
    started = time.monotonic()
    results = run_session([push] * trials, mode=mode, controller=controller, after=3.5)
    shared = results[0]
    times = sorted(r.recovery_time for r in results if r.recovered)
    row = {'case': name, 'mode': mode, 'controller': controller, 'push': push.label(),
           'recovered': f'{sum(r.recovered for r in results)}/{trials}',
           'falls': sum(r.fell for r in results),
           'median_recovery_s': round(statistics.median(times), 3) if times else None,
           'p90_recovery_s': round(times[math.ceil(0.9 * len(times)) - 1], 3) if times else None,
           'missed_periods': shared.count('reflex_node', 'missed_periods'),
           'late_ticks': shared.count('reflex_node', 'late_ticks'),
           'gate_closes': shared.count('primitive_generator', 'model_gate_closed'),
           'runaways': shared.count('sim_bridge', 'runaways'),
           'reflex_cpu_pct': _median_cpu(results, 'reflex_node'),
           'sim_cpu_pct': _median_cpu(results, 'sim_bridge'),
           'clean_exit': shared.clean_exit,
           'wall_s': round(time.monotonic() - started, 1)}
    for key in ('missed_periods', 'late_ticks', 'gate_closes', 'runaways'):
        if isinstance(row[key], float) and math.isnan(row[key]):
            row[key] = 0  # never counted
        else:
            row[key] = int(row[key])
    return row


def ratios(rows):
    """Return, per case and mode, each controller's median recovery time over the LQR's."""
    lqr = {(r['case'], r['mode']): r['median_recovery_s'] for r in rows
           if r['controller'] == 'lqr'}
    out = []
    for r in rows:
        base = lqr.get((r['case'], r['mode']))
        if r['controller'] == 'lqr' or base is None:
            continue
        mine = r['median_recovery_s']
        out.append({'case': r['case'], 'mode': r['mode'], 'controller': r['controller'],
                    'median_s': mine, 'lqr_median_s': base,
                    'ratio_lqr': round(mine / base, 3) if mine and base else None})
    return out


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=20, help='pushes per case and mode')
    parser.add_argument('--modes', default='realtime,lockstep')
    parser.add_argument('--cases', default='', help='comma-separated names (default: all)')
    parser.add_argument('--fraction', type=float, default=0.8,
                        help='of the capture limit, for the limit cases')
    parser.add_argument('--controllers', default='closed_loop,lqr',
                        help='primitive_generator.controller values, one launch each')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    if args.trials < 1 or not 0.0 < args.fraction <= 1.0:
        parser.error('--trials must be >= 1 and --fraction in (0, 1]')
    from hip_reflex.control.closed_loop_config import CONTROLLERS
    controllers = [c for c in args.controllers.split(',') if c]
    if not controllers or any(c not in CONTROLLERS for c in controllers):
        parser.error(f'--controllers must name some of {CONTROLLERS}, got {args.controllers!r}')
    modes = [m for m in args.modes.split(',') if m]
    table = cases(args.fraction)
    chosen = [c for c in args.cases.split(',') if c] or list(table)
    unknown = [c for c in chosen if c not in table]
    if unknown:
        parser.error(f'unknown case(s) {unknown}; known: {list(table)}')
    rows = []
    for mode in modes:
        for name in chosen:
            for controller in controllers:
                row = run_case(name, table[name], mode, args.trials, controller)
                rows.append(row)
                print(' | '.join(f'{k} {v}' for k, v in row.items()), flush=True)
    result = {'title': "Pushes recovered in the user's protocol (standing 3 s, pushed "
                       'while running; real time and lockstep)',
              'command': 'python benchmarks/bench_realtime.py ' + ' '.join(sys.argv[1:]),
              'cpu': cpu_model(), 'cores': os.cpu_count(), 'trials': args.trials,
              'load_average_1min': round(os.getloadavg()[0], 2), 'table': rows,
              'ratios': ratios(rows),
              'notes': 'One launch per case and mode; recovery from the ground truth '
                       '(|S| < 0.01 m/s, |theta| < 0.01 rad, |theta_dot| < 0.05 rad/s for '
                       '0.5 s); after a fall the observer resets the simulator.'}
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
