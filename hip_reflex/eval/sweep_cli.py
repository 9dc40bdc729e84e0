"""
The ``sweep`` executable: every sweep of episodes on one engine (``ros2 run hip_reflex sweep``).

Sub-commands (each writes ``DIR/episodes.csv``, one row per episode sorted by
``episode``, and ``DIR/summary.json``; a rerun into the same ``DIR`` computes
only the episodes not yet stored):

- ``montecarlo``: the robustness Monte Carlo (:mod:`hip_reflex.eval.sweep_montecarlo`);
- ``maps``: the capture maps, one episode per grid point;
- ``margin``: the largest recovered push per controller and actuator (bisections);
- ``lqr``: the seeded random search of the LQR weights;
- ``size``: a robot's hips: capture region, largest push, tau_max for a push.

By default the episodes run on a local Dask cluster of ``--workers``
processes; ``--address`` joins a running scheduler instead.
"""

import argparse
import ast
import json
from pathlib import Path
import sys

from hip_reflex.errors import InvalidInput
from hip_reflex.eval.sweep_engine import run_sweep, sweep_client, SweepError
from hip_reflex.eval.sweep_store import EPISODES_CSV, write_csv

__all__ = ['main', 'parser']

SUMMARY_JSON = 'summary.json'


def _floats(text):
    try:
        return tuple(float(v) for v in text.split(','))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f'need comma-separated numbers, got {text!r}') from exc


def _nonnegative(text):
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f'need a number, got {text!r}') from exc
    if not value >= 0.0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'need a finite number >= 0, got {text!r}')
    return value


def _names(text):
    return tuple(v for v in text.split(',') if v)


def _assignment(text):
    name, sep, value = text.partition('=')
    if not sep:
        raise argparse.ArgumentTypeError(f'need NAME=VALUE, got {text!r}')
    try:
        return name, ast.literal_eval(value)
    except (ValueError, SyntaxError) as exc:
        raise argparse.ArgumentTypeError(f'{name}: not a Python literal: {value!r}') from exc


def _common(sub, episodes_help=None, episodes_default=None):
    sub.add_argument('--out', type=Path, required=True, help='result directory DIR')
    sub.add_argument('--workers', type=int, default=None,
                     help='local cluster worker processes (default: all cores)')
    sub.add_argument('--address', default=None,
                     help='join this running Dask scheduler instead (e.g. tcp://host:8786)')
    sub.add_argument('--seed', type=int, default=0, help='base seed')
    sub.add_argument('--no-progress', action='store_true', help='no progress bar')
    if episodes_help:
        sub.add_argument('--episodes', type=int, default=episodes_default, help=episodes_help)


def _modules():
    """Return the modules of the other sub-commands (``add_arguments``, ``COMMANDS``)."""
    from hip_reflex.eval import sweep_capture, sweep_lqr, sweep_margin, sweep_size
    return sweep_capture, sweep_margin, sweep_lqr, sweep_size


def parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``sweep``."""
    from hip_reflex.eval import sweep_montecarlo as mc
    top = argparse.ArgumentParser(prog='sweep', description=__doc__.split('\n\n')[0])
    subs = top.add_subparsers(dest='command', required=True)
    m = subs.add_parser('montecarlo', help='robustness Monte Carlo with faults')
    _common(m, 'fault draws per push size (each played by every controller)', 40)
    m.add_argument('--limit', type=float, default=None,
                   help='fault-free limit x_dot0 [m/s] (default: bisection, stored in DIR/limit)')
    m.add_argument('--fractions', type=_floats, default=mc.FRACTIONS,
                   help='push sizes as fractions of the limit, comma-separated')
    m.add_argument('--controllers', type=_names, default=mc.CONTROLLERS,
                   help=f'comma-separated, of {sorted(mc.LABELS)}')
    m.add_argument('--stand', type=_nonnegative, default=0.0, metavar='S',
                   help="stand S seconds, then push (the user's protocol); 0 (default): "
                   'the push at reset')
    m.add_argument('--fault', type=_assignment, action='append', default=[],
                   metavar='NAME=VALUE', help='change a FaultConfig field (repeatable), '
                   'e.g. mass_error=0.0')
    for module in _modules():
        module.add_arguments(subs, _common)
    return top


def _montecarlo(args, client):
    from hip_reflex.eval import sweep_montecarlo as mc
    progress = not args.no_progress
    limit = args.limit
    if limit is None:
        spec = {'episode': 0, 'controller': 'closed_loop', 'iterations': 7}
        done = run_sweep(client, mc.limit_episode, [spec], args.out / 'limit',
                         {'sweep': 'fault_free_limit', **spec}, progress=progress,
                         description='fault-free limit')
        if done.errors:
            raise SweepError(f'the fault-free bisection failed: {done.records[0]["error"]}')
        limit = done.records[0]['limit']
    faults = mc.fault_config(dict(args.fault))
    specs = mc.montecarlo_specs(limit, args.episodes, args.seed, args.fractions,
                                args.controllers)
    params = mc.parameters_of(limit, args.episodes, args.seed, args.fractions,
                              args.controllers, faults, args.stand)
    from functools import partial
    result = run_sweep(client, partial(mc.montecarlo_episode, faults=faults, stand=args.stand),
                       specs, args.out,
                       params, progress=progress, description='montecarlo')
    table = mc.summarise(result.records)
    summary = {'sweep': 'montecarlo', 'limit_x_dot0': limit, 'parameters': params,
               'table': table, 'targets': mc.targets(table)}
    for t in summary['targets']:
        print(f'{t["target"]}: {"met" if t["met"] else "NOT met"} '
              f'(lower bound {t["ci_low_met"]}); {t["detail"]}')
    return result, summary


def finish(args, result, summary):
    """Write ``DIR/episodes.csv`` and ``DIR/summary.json`` of a sweep; print its counts."""
    write_csv(result.records, args.out / EPISODES_CSV)
    summary = {**summary, 'episodes': len(result.records), 'computed': result.computed,
               'skipped': result.skipped, 'errors': result.errors, 'wall_s': result.wall_s}
    (args.out / SUMMARY_JSON).write_text(json.dumps(summary, indent=1, default=str) + '\n')
    print(f'{len(result.records)} episodes ({result.computed} computed, {result.skipped} '
          f'already stored, {result.errors} with errors) in {result.wall_s:.1f} s; wrote '
          f'{args.out / EPISODES_CSV} and {args.out / SUMMARY_JSON}')


def main(argv=None) -> int:
    """Run ``sweep`` (``argv`` default ``sys.argv[1:]``); return the exit status."""
    args = parser().parse_args(argv)
    commands = {'montecarlo': _montecarlo}
    for module in _modules():
        commands.update(module.COMMANDS)
    try:
        with sweep_client(args.workers, args.address) as client:
            result, summary = commands[args.command](args, client)
    except InvalidInput as exc:  # bad settings, or DIR holds another sweep
        print(f'sweep: {exc}', file=sys.stderr)
        return 2
    finish(args, result, summary)
    return 0


if __name__ == '__main__':
    sys.exit(main())
