"""
Robustness Monte Carlo: pushes with sensor faults and model error.

Without ROS, on the SEA biped: :func:`hip_reflex.eval.evaluation.run_episode`
(plant, estimator, detector, commander at 1 kHz) plays a
:class:`hip_reflex.eval.faulty_plant.FaultyPlant` (IMU noise and bias, encoder noise,
10 % dropped joint and IMU samples, 1-5 ms sensing delay, mass, trunk inertia
and CoM height of the simulated robot off by up to +-20 %, SEA stiffness by
up to +-30 %; the controllers start from their nominal model, and all but the
fixed-gain LQR identify the torque gains online, :mod:`hip_reflex.estimation.adaptation`).

1. The *fault-free region* of the closed-loop reflex: the largest push
   ``x_dot0`` (through the CoM, ``x0 = 0``) it recovers without faults and
   without noise, by bisection (assumes the recovered set is an interval).
2. Pushes of fractions of that limit; per push size ``i`` ``n`` fault draws
   ``k``, each seeded ``default_rng([seed, i, k])`` and played by every
   controller with the same draw and noise (common random numbers).
3. Per push size and controller: recovery rate (recovery test on the
   ground truth) with its Wilson 95 % interval
   (``scipy.stats.binomtest(...).proportion_ci(method='wilson')``), falls,
   median and 90th-percentile recovery time of the recovered episodes (from
   the push, the sensing delay added back).

Writes the markdown tables (``--markdown PATH``, for docs/robustness.md) and
JSON (``--json PATH``).  The episodes, seeds and statistics are
:mod:`hip_reflex.eval.sweep_montecarlo`, run as a sweep on a local Dask
cluster (:mod:`hip_reflex.eval.sweep_engine`; ``--out DIR`` keeps the
per-episode store, so a rerun resumes; ``sweep montecarlo`` is the same
sweep as an installed executable).

    PYTHONPATH=. .venv/bin/python benchmarks/montecarlo.py [--quick] [--n 40] \
        [--json out.json] [--markdown tables.md]
"""

import argparse
from dataclasses import replace
from functools import partial
import json
import math
from pathlib import Path
import tempfile
import time

from hip_reflex.eval import sweep_montecarlo as mc
from hip_reflex.eval.faults import FaultConfig, NO_FAULTS
from hip_reflex.eval.sweep_engine import run_sweep, sweep_client
from hip_reflex.eval.sweep_montecarlo import CONTROLLERS, FRACTIONS, LABELS, wilson
from machine import cpu_model
import numpy as np


#: One fault group at a time (the others off), for ``--breakdown``.
GROUPS = {
    'IMU noise': {'pitch_noise': 0.001, 'gyro_noise': 0.01, 'accel_noise': 0.05},
    'IMU bias': {'pitch_bias': 0.0002, 'gyro_bias': 0.0005},
    'encoder noise': {'joint_position_noise': 5e-4, 'joint_velocity_noise': 0.01},
    '10 % drops': {'drop_probability': 0.1},
    '1-5 ms delay': {'delay_ticks': (1, 5)},
    'mass +-20 %': {'mass_error': 0.2},
    'inertia +-20 %': {'inertia_error': 0.2},
    'CoM height +-20 %': {'com_height_error': 0.2},
    'SEA stiffness +-30 %': {'stiffness_error': 0.3},
}
BREAKDOWN_CONTROLLERS = ('closed_loop', 'lqr', 'lqr_fixed')


def fault_free_limit(client, directory, controller='closed_loop', iterations=7):
    """Bisection on ``x_dot0`` [m/s]: the largest push recovered without faults (one task)."""
    spec = {'episode': 0, 'controller': controller, 'iterations': iterations}
    done = run_sweep(client, mc.limit_episode, [spec], directory,
                     {'sweep': 'fault_free_limit', **spec}, description='fault-free limit')
    if done.errors:
        raise SystemExit(f'fault-free bisection failed: {done.records[0]["error"]}')
    return done.records[0]['limit']


def sweep(client, directory, limit, fractions, n, seed, faults, controllers=CONTROLLERS):
    """Run the Monte Carlo episodes; return ``{(i, k): {controller: record}}`` and the result."""
    specs = mc.montecarlo_specs(limit, n, seed, fractions, controllers)
    params = mc.parameters_of(limit, n, seed, fractions, controllers, faults)
    result = run_sweep(client, partial(mc.montecarlo_episode, faults=faults), specs,
                       directory, params, description='montecarlo')
    runs = {}
    for r in result.records:
        runs.setdefault((r['size_index'], r['draw']), {})[r['controller']] = r
    return runs, result


def _draw(record):
    """Return the fault draw of a record as :meth:`FaultDraw.as_dict` gives it."""
    draw = {k[len('fault_'):]: v for k, v in record.items() if k.startswith('fault_')}
    draw['gyro_bias'] = [draw.pop(f'gyro_bias_{a}', None) for a in range(3)]
    return draw


def _legacy(record):
    """``[recovered, fallen, recovery time, draw]`` of a record (the JSON's ``draws``)."""
    return [bool(record.get('recovered')), bool(record.get('fallen')),
            record.get('recovery_time_s'), _draw(record)]


def breakdown(client, directory, limit, fraction, n, seed):
    """Each fault group alone at one push size: rows per group and controller."""
    rows = []
    for g_index, (g, changes) in enumerate(GROUPS.items()):
        faults = replace(NO_FAULTS, **changes)
        runs, _ = sweep(client, Path(directory) / f'group{g_index}', limit, (fraction,), n,
                        seed, faults, BREAKDOWN_CONTROLLERS)
        for c in BREAKDOWN_CONTROLLERS:
            group = [runs[(0, k)][c] for k in range(n)]
            ok = sum(bool(r.get('recovered')) for r in group)
            low, high = wilson(ok, n)
            times = [r['recovery_time_s'] for r in group if r.get('recovered')]
            rows.append({'faults': g, 'controller': c, 'recovered': ok, 'n': n,
                         'rate': ok / n, 'ci_low': low, 'ci_high': high,
                         'falls': sum(bool(r.get('fallen')) for r in group),
                         'median_time': float(np.median(times)) if times else None})
    return rows


def breakdown_markdown(rows, limit, fraction, seed):
    """Return the markdown table of a breakdown."""
    lines = [f'Each fault group alone, push x_dot0 = {fraction * limit:.3f} m/s '
             f'({fraction:.2f} of the fault-free limit), seeds {seed} + k:', '',
             '| faults | controller | recovered | rate [95 % CI] | falls | median recovery [s] |',
             '|---|---|---|---|---|---|']
    for r in rows:
        t = '-' if r['median_time'] is None else f'{r["median_time"]:.2f}'
        lines.append(f'| {r["faults"]} | {LABELS[r["controller"]]} | {r["recovered"]}/{r["n"]} '
                     f'| {r["rate"]:.3f} [{r["ci_low"]:.3f}, {r["ci_high"]:.3f}] '
                     f'| {r["falls"]} | {t} |')
    return '\n'.join(lines) + '\n'


#: Fault-draw entries for the sensitivity table: (label, key, function of the value).
SENSITIVITY = (('mass', 'mass_scale', lambda v: abs(v - 1.0)),
               ('trunk inertia', 'inertia_scale', lambda v: abs(v - 1.0)),
               ('CoM height', 'com_height_scale', lambda v: abs(v - 1.0)),
               ('hip stiffness', 'hip_stiffness_scale', lambda v: abs(v - 1.0)),
               ('knee stiffness', 'knee_stiffness_scale', lambda v: abs(v - 1.0)),
               ('delay', 'delay_ticks', float))


def sensitivity(draws, controllers=('closed_loop', 'lqr', 'lqr_fixed')):
    """
    Recovery rate over all push sizes split at the median of each fault's size.

    ``draws`` maps ``'i,k'`` to ``{controller: [recovered, fallen, time, draw dict]}``
    (the JSON of a run).  Returns rows ``{fault, controller, small, large}`` with
    ``'ok/n'`` strings for the draws below and at or above the median.
    """
    rows = []
    for label, key, size in SENSITIVITY:
        values = [size(r[controllers[0]][3][key]) for r in draws.values()]
        if max(values) == min(values):
            continue  # this fault was off
        cut = float(np.median(values))
        for c in controllers:
            small = [bool(r[c][0]) for r in draws.values() if size(r[c][3][key]) < cut]
            large = [bool(r[c][0]) for r in draws.values() if size(r[c][3][key]) >= cut]
            rows.append({'fault': label, 'split': cut, 'controller': c,
                         'small': f'{sum(small)}/{len(small)}',
                         'large': f'{sum(large)}/{len(large)}'})
    return rows


def median_ci(times, seed=0):
    """Percentile-bootstrap 95 % interval of the median recovery time (None if < 3)."""
    if len(times) < 3:
        return None
    from scipy.stats import bootstrap
    res = bootstrap((np.asarray(times),), np.median, n_resamples=2000, method='percentile',
                    random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(draws, fractions, limit):
    """Return the package's table (:func:`sweep_montecarlo.summarise`) with median CIs."""
    records = [{'fraction': fractions[int(key.split(',')[0])], 'controller': c,
                'x_dot0': fractions[int(key.split(',')[0])] * limit, 'recovered': v[0],
                'fallen': v[1], 'recovery_time_s': v[2]}
               for key, runs in draws.items() for c, v in runs.items()]
    table = mc.summarise(records)
    for row in table:
        times = [r['recovery_time_s'] for r in records if r['recovered']
                 and r['fraction'] == row['fraction'] and r['controller'] == row['controller']]
        row['median_time_ci'] = median_ci(times)
    return table


def markdown(out):
    """Return the markdown tables of a run."""
    lines = [f'Fault-free limit of the closed-loop reflex: x_dot0 = {out["limit"]:.4f} m/s '
             f'({out["limit"] / out["phi"]:.3f} Phi, Phi = {out["phi"]:.4f} m/s); '
             f'{out["n"]} fault draws per push size, seeds {out["seeds"]}; '
             f'{out["episodes"]} episodes in {out["seconds"]:.0f} s on {out["cpu"]}.', '',
             '| push x_dot0 [m/s] (fraction of limit) | controller | recovered | rate '
             '[95 % CI] | falls | recovery time median [95 % CI] / p90 [s] |',
             '|---|---|---|---|---|---|']
    for r in out['table']:
        ci = r.get('median_time_ci')
        ci = '' if not ci else f' [{ci[0]:.2f}, {ci[1]:.2f}]'
        times = ('-' if r['median_time'] is None
                 else f'{r["median_time"]:.2f}{ci} / {r["p90_time"]:.2f}')
        lines.append(f'| {r["x_dot0"]:.3f} ({r["fraction"]:.2f}) | {LABELS[r["controller"]]} '
                     f'| {r["recovered"]}/{r["n"]} | {r["rate"]:.3f} [{r["ci_low"]:.3f}, '
                     f'{r["ci_high"]:.3f}] | {r["falls"]} | {times} |')
    lines += ['', 'Recovery rate (all push sizes) by fault size, split at its median:', '',
              '| fault | split at | controller | below | at or above |', '|---|---|---|---|---|']
    present = [c for c in ('closed_loop', 'lqr', 'lqr_fixed')
               if all(c in runs for runs in out['draws'].values())]
    for r in sensitivity(out['draws'], present) if present else []:
        lines.append(f'| {r["fault"]} | {r["split"]:.3g} | {LABELS[r["controller"]]} '
                     f'| {r["small"]} | {r["large"]} |')
    lines += ['', '| target | met | 95 % CI lower bound meets it | detail |',
              '|---|---|---|---|']
    for t in out['targets']:
        low = {None: '-', True: 'yes', False: 'NO'}[t.get('ci_low_met')]
        lines.append(f'| {t["target"]} | {"yes" if t["met"] else "NO"} | {low} '
                     f'| {t["detail"]} |')
    return '\n'.join(lines) + '\n'


def write_outputs(args, text, payload=None, **json_options):
    """Print ``text``; write it to ``--markdown`` and ``payload`` to ``--json`` if given."""
    print(text)
    if args.markdown:
        with open(args.markdown, 'w') as handle:
            handle.write(text)
    if args.json and payload is not None:
        with open(args.json, 'w') as handle:
            json.dump(payload, handle, indent=1, **json_options)


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--n', type=int, default=40, help='fault draws per push size')
    parser.add_argument('--quick', action='store_true', help='6 draws per push size')
    parser.add_argument('--seed', type=int, default=8000, help='base seed')
    parser.add_argument('--workers', type=int, default=2, help='local cluster processes')
    parser.add_argument('--address', default=None, help='a running Dask scheduler instead')
    parser.add_argument('--out', default=None,
                        help='sweep directory, kept for a resume (default: a temporary one)')
    parser.add_argument('--limit', type=float, default=None,
                        help='fault-free limit x_dot0 [m/s] (default: bisection)')
    parser.add_argument('--fractions', default=','.join(str(f) for f in FRACTIONS),
                        help='push sizes as fractions of the limit, comma-separated')
    parser.add_argument('--controllers', default=','.join(CONTROLLERS))
    parser.add_argument('--breakdown', type=float, default=None, metavar='FRACTION',
                        help='instead: each fault group alone at this fraction of the limit')
    parser.add_argument('--no-model-error', action='store_true',
                        help='sensor faults and SEA stiffness only (mass, inertia, CoM '
                             'height nominal)')
    parser.add_argument('--rerender', default=None, metavar='JSON',
                        help='instead: rebuild the tables from the JSON of a run')
    parser.add_argument('--json', default=None)
    parser.add_argument('--markdown', default=None)
    args = parser.parse_args()
    if args.rerender:
        with open(args.rerender) as handle:
            out = json.load(handle)
        out['table'] = summarise(out['draws'], out['fractions'], out['limit'])
        out['targets'] = mc.targets(out['table'])
        write_outputs(args, markdown(out))
        return
    n = 6 if args.quick else args.n
    fractions = tuple(float(f) for f in args.fractions.split(','))
    controllers = tuple(args.controllers.split(','))
    start = time.time()
    from hip_reflex.control.control_defaults import IDENTIFIED
    with tempfile.TemporaryDirectory() as tmp, \
            sweep_client(args.workers, args.address) as client:
        directory = Path(args.out or tmp)
        limit = (fault_free_limit(client, directory / 'limit') if args.limit is None
                 else args.limit)
        print(f'fault-free limit of the closed-loop reflex: x_dot0 = {limit:.4f} m/s',
              flush=True)
        if args.breakdown is not None:
            rows = breakdown(client, directory / 'breakdown', limit, args.breakdown, n,
                             args.seed)
            write_outputs(args, breakdown_markdown(rows, limit, args.breakdown, args.seed),
                          {'title': 'Robustness Monte Carlo: one fault group at a time',
                           'cpu': cpu_model(), 'limit': limit, 'fraction': args.breakdown,
                           'n': n, 'seed': args.seed, 'seconds': time.time() - start,
                           'table': rows})
            return
        faults = FaultConfig()
        if args.no_model_error:
            faults = replace(faults, mass_error=0.0, inertia_error=0.0, com_height_error=0.0)
        runs, result = sweep(client, directory, limit, fractions, n, args.seed, faults,
                             controllers)
    draws = {f'{i},{k}': {c: _legacy(r) for c, r in by_controller.items()}
             for (i, k), by_controller in sorted(runs.items())}
    table = summarise(draws, fractions, limit)
    out = {'title': 'Robustness Monte Carlo (faults and model error, SEA biped, no ROS)',
           'cpu': cpu_model(), 'phi': IDENTIFIED.phi, 'limit': limit, 'n': n,
           'seeds': f'default_rng([{args.seed}, i, k]) (i push size 0-{len(fractions) - 1}, '
                    f'k draw 0-{n - 1})',
           'faults': faults.__dict__ | {'delay_ticks': list(faults.delay_ticks)},
           'fractions': list(fractions), 'episodes': len(result.records),
           'errors': result.errors, 'seconds': time.time() - start, 'table': table,
           'draws': draws}
    out['targets'] = mc.targets(table)
    write_outputs(args, markdown(out), out, default=lambda v: None if v is None else str(v))
    if not all(math.isfinite(r['rate']) for r in table):  # pragma: no cover - defensive
        raise SystemExit('non-finite rate')


if __name__ == '__main__':
    main()
