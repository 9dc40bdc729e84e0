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
2. Pushes of fractions of that limit; per push size ``n`` fault draws, each
   seeded ``seed + 1000 * size_index + episode`` and played by every
   controller with the same draw and noise (common random numbers).
3. Per push size and controller: recovery rate (recovery test on the
   ground truth) with its Wilson 95 % interval
   (``scipy.stats.binomtest(...).proportion_ci(method='wilson')``), falls,
   median and 90th-percentile recovery time of the recovered episodes (from
   the push, the sensing delay added back).

Writes the markdown tables (``--markdown PATH``, for docs/robustness.md) and
JSON (``--json PATH``).  At most 2 worker processes.

    PYTHONPATH=. .venv/bin/python benchmarks/montecarlo.py [--quick] [--n 40] \
        [--json out.json] [--markdown tables.md]
"""

import argparse
from dataclasses import replace
import json
import math
import multiprocessing
import time

from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.faults import FaultConfig, NO_FAULTS
from hip_reflex.eval.faulty_plant import FaultyPlant
from machine import cpu_model
import numpy as np
from scipy.stats import binomtest


CONTROLLERS = ('closed_loop', 'open_loop', 'lqr', 'lqr_fixed', 'pratt')
LABELS = {'closed_loop': 'closed-loop reflex', 'open_loop': 'open-loop primitive + LQR',
          'lqr': 'tuned LQR, adaptive', 'lqr_fixed': 'tuned LQR, fixed gain',
          'pratt': 'Pratt + LQR', 'closed_loop_fixed': 'closed-loop reflex, no adaptation'}
#: Controller keys that are not ``CommanderConfig.controller`` values: (controller, changes).
VARIANTS = {'lqr_fixed': ('lqr', {'adaptation': AdaptationConfig(enabled=False)}),
            'closed_loop_fixed': ('closed_loop', {'adaptation': AdaptationConfig(enabled=False)})}
FRACTIONS = (0.25, 0.5, 0.65, 0.8, 0.9, 1.0)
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
DURATION = 4.0  # [s]
HOLD = 0.5  # [s] recovered for this long ends the episode


def config_of(key):
    """Return the CommanderConfig of a controller key (:data:`LABELS`)."""
    controller, changes = VARIANTS.get(key, (key, {}))
    return controller_config(controller, **changes)


def episode(controller, x_dot, seed, faults):
    """Return ``(recovered, fallen, recovery_time, draw)`` of one faulty episode."""
    with FaultyPlant(faults, np.random.default_rng(seed)) as plant:
        r = run_episode(config_of(controller), Push(dx_dot=x_dot),
                        duration=DURATION, seed=None, plant=plant, record=False,
                        stop_on_recovery=HOLD)
        t = None if r.recovery_time is None else r.recovery_time + plant.delay
        return r.recovered, r.fallen, t, plant.draw.as_dict()


def fault_free_limit(controller='closed_loop', iterations=7):
    """Bisection on ``x_dot0`` [m/s]: the largest push recovered without faults."""
    from hip_reflex.control.control_defaults import IDENTIFIED
    lo, hi = 0.0, IDENTIFIED.phi
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        ok = episode(controller, mid, 0, NO_FAULTS)[0]
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo


def _job(job):
    i, k, x_dot, seed, faults = job
    out = {}
    for controller in CONTROLLERS:
        out[controller] = episode(controller, x_dot, seed, faults)
    return i, k, seed, out


def _group_job(job):
    g, k, x_dot, seed = job
    faults = replace(NO_FAULTS, **GROUPS[g])
    return g, k, {c: episode(c, x_dot, seed, faults) for c in BREAKDOWN_CONTROLLERS}


def breakdown(limit, fraction, n, seed, workers):
    """Each fault group alone at one push size: rows per group and controller."""
    jobs = [(g, k, fraction * limit, seed + k) for g in GROUPS for k in range(n)]
    results = {}
    with multiprocessing.Pool(workers) as pool:
        for g, k, res in pool.imap_unordered(_group_job, jobs):
            results[(g, k)] = res
    rows = []
    for g in GROUPS:
        for c in BREAKDOWN_CONTROLLERS:
            runs = [results[(g, k)][c] for k in range(n)]
            ok = sum(bool(r[0]) for r in runs)
            low, high = wilson(ok, n)
            times = [r[2] for r in runs if r[0]]
            rows.append({'faults': g, 'controller': c, 'recovered': ok, 'n': n,
                         'rate': ok / n, 'ci_low': low, 'ci_high': high,
                         'falls': sum(bool(r[1]) for r in runs),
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


def wilson(successes, n):
    """Return the Wilson 95 % interval of a binomial proportion."""
    ci = binomtest(successes, n).proportion_ci(confidence_level=0.95, method='wilson')
    return float(ci.low), float(ci.high)


def summarise(results, fractions, limit, n):
    """Per push size and controller: rate, interval, falls, recovery time percentiles."""
    table = []
    for i, fraction in enumerate(fractions):
        for controller in CONTROLLERS:
            runs = [results[(i, k)][controller] for k in range(n)]
            ok = sum(bool(r[0]) for r in runs)
            times = [r[2] for r in runs if r[0]]
            low, high = wilson(ok, n)
            table.append({
                'fraction': fraction, 'x_dot0': fraction * limit, 'controller': controller,
                'recovered': ok, 'n': n, 'rate': ok / n, 'ci_low': low, 'ci_high': high,
                'falls': sum(bool(r[1]) for r in runs),
                'median_time': float(np.median(times)) if times else None,
                'median_time_ci': median_ci(times),
                'p90_time': float(np.percentile(times, 90)) if times else None})
    return table


def targets(table):
    """Check the robustness targets; return a list of {target, met, detail}."""
    rows = {(r['fraction'], r['controller']): r for r in table}
    fractions = sorted({r['fraction'] for r in table})
    out = []
    for bound, rate in ((0.5, 0.99), (0.8, 0.90)):
        sel = [rows[(f, 'closed_loop')] for f in fractions if f <= bound + 1e-9]
        ok = sum(r['recovered'] for r in sel)
        n = sum(r['n'] for r in sel)
        low, high = wilson(ok, n)
        out.append({'target': f'closed-loop reflex recovers >= {rate:.0%} of pushes up to '
                              f'{bound:.0%} of its fault-free region',
                    'met': ok / n >= rate,
                    'detail': f'{ok}/{n} = {ok / n:.3f} (95 % CI {low:.3f}-{high:.3f}); the '
                              f'interval lower bound '
                              f'{"meets" if low >= rate else "does not meet"} it'})
    for baseline in ('lqr_fixed', 'lqr'):
        worse = [f for f in fractions if rows[(f, 'closed_loop')]['recovered']
                 < rows[(f, baseline)]['recovered']]
        out.append({'target': f'closed-loop reflex never recovers fewer pushes than the '
                              f'{LABELS[baseline]}',
                    'met': not worse,
                    'detail': 'fewer at fractions ' + ', '.join(
                        f'{f:.2f} ({rows[(f, "closed_loop")]["recovered"]} vs '
                        f'{rows[(f, baseline)]["recovered"]})' for f in worse)
                    if worse else 'at no push size'})
    return out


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
    for r in sensitivity(out['draws']):
        lines.append(f'| {r["fault"]} | {r["split"]:.3g} | {LABELS[r["controller"]]} '
                     f'| {r["small"]} | {r["large"]} |')
    lines += ['', '| target | met | detail |', '|---|---|---|']
    for t in out['targets']:
        lines.append(f'| {t["target"]} | {"yes" if t["met"] else "NO"} | {t["detail"]} |')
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
    parser.add_argument('--workers', type=int, default=2, choices=(1, 2))
    parser.add_argument('--limit', type=float, default=None,
                        help='fault-free limit x_dot0 [m/s] (default: bisection)')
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
        out['table'] = summarise(
            {tuple(int(v) for v in key.split(',')): r for key, r in out['draws'].items()},
            out['fractions'], out['limit'], out['n'])
        out['targets'] = targets(out['table'])
        write_outputs(args, markdown(out))
        return
    n = 6 if args.quick else args.n
    start = time.time()
    from hip_reflex.control.control_defaults import IDENTIFIED
    limit = fault_free_limit() if args.limit is None else args.limit
    print(f'fault-free limit of the closed-loop reflex: x_dot0 = {limit:.4f} m/s', flush=True)
    if args.breakdown is not None:
        rows = breakdown(limit, args.breakdown, n, args.seed, args.workers)
        write_outputs(args, breakdown_markdown(rows, limit, args.breakdown, args.seed),
                      {'title': 'Robustness Monte Carlo: one fault group at a time',
                       'cpu': cpu_model(), 'limit': limit, 'fraction': args.breakdown,
                       'n': n, 'seed': args.seed, 'seconds': time.time() - start,
                       'table': rows})
        return
    faults = FaultConfig()
    if args.no_model_error:
        faults = replace(faults, mass_error=0.0, inertia_error=0.0, com_height_error=0.0)
    jobs = [(i, k, f * limit, args.seed + 1000 * i + k, faults)
            for i, f in enumerate(FRACTIONS) for k in range(n)]
    results = {}
    with multiprocessing.Pool(args.workers) as pool:
        for i, k, seed, res in pool.imap_unordered(_job, jobs):
            results[(i, k)] = res
            done = len(results)
            if done % 10 == 0:
                print(f'{done}/{len(jobs)} draws, {time.time() - start:.0f} s', flush=True)
    table = summarise(results, FRACTIONS, limit, n)
    out = {'title': 'Robustness Monte Carlo (faults and model error, SEA biped, no ROS)',
           'cpu': cpu_model(), 'phi': IDENTIFIED.phi, 'limit': limit, 'n': n,
           'seeds': f'{args.seed} + 1000 i + k (i push size 0-{len(FRACTIONS) - 1}, '
                    f'k draw 0-{n - 1})',
           'faults': faults.__dict__ | {'delay_ticks': list(faults.delay_ticks)},
           'fractions': list(FRACTIONS), 'episodes': len(jobs) * len(CONTROLLERS),
           'seconds': time.time() - start, 'table': table,
           'draws': {f'{i},{k}': {c: list(v) for c, v in r.items()}
                     for (i, k), r in sorted(results.items())}}
    out['targets'] = targets(table)
    write_outputs(args, markdown(out), out, default=lambda v: None if v is None else str(v))
    if not all(math.isfinite(r['rate']) for r in table):  # pragma: no cover - defensive
        raise SystemExit('non-finite rate')


if __name__ == '__main__':
    main()
