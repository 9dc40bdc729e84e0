"""
The robustness Monte Carlo as sweep episodes: pushes with faults, and its statistics.

One episode is one controller against one push ``x_dot0`` (through the
CoM, a fraction of the fault-free limit) on a
:class:`hip_reflex.eval.faulty_plant.FaultyPlant` with one fault draw of a
:class:`hip_reflex.eval.faults.FaultConfig` (whatever faults that config
has: sensor faults, model error, and any added to it later), played by
:func:`hip_reflex.eval.evaluation.run_episode`, the robot's Commander.

Seeds: the draw of push size ``i``, draw ``k`` comes from
``numpy.random.default_rng([seed, i, k])`` (independent streams for any
number of draws); every controller plays the same draw and noise (common
random numbers).  The episode id is ``(i n + k) c + j`` for controller
``j`` of ``c`` and ``n`` draws per push size.

Statistics (:func:`summarise`, :func:`targets`): recovery rate per push size
and controller with its Wilson 95 % interval
(``scipy.stats.binomtest(...).proportion_ci(method='wilson')``); an episode
that crashed counts as not recovered.
"""

from dataclasses import asdict, fields, replace
import math

from hip_reflex.control.payload import PayloadConfig
from hip_reflex.estimation.adaptation import AdaptationConfig
from hip_reflex.eval.evaluation import controller_config, Push, run_episode
from hip_reflex.eval.faults import FaultConfig, NO_FAULTS
from hip_reflex.eval.faulty_plant import FaultyPlant
from hip_reflex.eval.sweep_engine import SweepError
from hip_reflex.eval.sweep_store import flatten
import numpy as np

__all__ = ['CONTROLLERS', 'FRACTIONS', 'LABELS', 'config_of', 'fault_config', 'limit_episode',
           'montecarlo_episode', 'montecarlo_specs', 'summarise', 'targets', 'wilson']

CONTROLLERS = ('closed_loop', 'open_loop', 'lqr', 'lqr_fixed', 'pratt')
LABELS = {'closed_loop': 'closed-loop reflex', 'open_loop': 'open-loop primitive + LQR',
          'lqr': 'tuned LQR, adaptive', 'lqr_fixed': 'tuned LQR, fixed gain',
          'pratt': 'Pratt + LQR', 'closed_loop_fixed': 'closed-loop reflex, no adaptation',
          'closed_loop_payload': 'closed-loop reflex, payload estimate on'}
#: Controller keys that are not ``CommanderConfig.controller`` values: (controller, changes).
VARIANTS = {'lqr_fixed': ('lqr', {'adaptation': AdaptationConfig(enabled=False)}),
            'closed_loop_fixed': ('closed_loop', {'adaptation': AdaptationConfig(enabled=False)}),
            'closed_loop_payload': ('closed_loop', {'payload': PayloadConfig(enabled=True)})}
FRACTIONS = (0.25, 0.5, 0.65, 0.8, 0.9, 1.0)
DURATION = 4.0  # [s]
HOLD = 0.5  # [s] recovered for this long ends the episode
#: The targets: (fraction of the fault-free limit up to which, recovery rate).
TARGETS = ((0.5, 0.99), (0.8, 0.90))


def config_of(key):
    """Return the CommanderConfig of a controller key (:data:`LABELS`)."""
    if key not in LABELS:
        raise SweepError(f'controller must be one of {sorted(LABELS)}, got {key!r}')
    controller, changes = VARIANTS.get(key, (key, {}))
    return controller_config(controller, **changes)


def fault_config(overrides=None, base=None) -> FaultConfig:
    """
    Return ``base`` (default ``FaultConfig()``, every fault) with fields changed.

    ``overrides`` maps :class:`FaultConfig` field names to values; a name that
    is not a field raises :class:`SweepError` naming it.
    """
    base = FaultConfig() if base is None else base
    names = {f.name for f in fields(FaultConfig)}
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise SweepError(f'not FaultConfig fields: {unknown} (fields: {sorted(names)})')
    return replace(base, **overrides)


def episode(controller, x_dot, rng, faults, stand=0.0):
    """
    Return ``(EpisodeResult, plant delay [s], fault draw dict)`` of one faulty episode.

    ``stand`` [s] > 0: the robot stands that long, then the push comes as an
    impulse (the user's protocol); 0: the push is the reset's perturbation.
    The result's ``recovery_time`` is from the push either way.
    """
    push, later = (Push(), (stand, x_dot, 0.0)) if stand > 0.0 else (Push(dx_dot=x_dot), None)
    with FaultyPlant(faults, rng) as plant:
        r = run_episode(config_of(controller), push, duration=stand + DURATION, seed=None,
                        plant=plant, record=False, stop_on_recovery=HOLD, second_push=later)
        if later is not None and r.recovery_time is not None:
            r = replace(r, recovery_time=r.recovery_time - stand)
        return r, plant.delay, plant.draw.as_dict()


def montecarlo_episode(spec: dict, faults: FaultConfig, stand: float = 0.0) -> dict:
    """
    One Monte Carlo episode of a spec from :func:`montecarlo_specs`.

    Returns ``recovered``, ``fallen``, ``recovery_time_s`` (from the push, the
    sensing delay added back; None if not recovered), ``peak_pitch_rad`` and
    the fault draw (``fault_*`` columns).
    """
    rng = np.random.default_rng([spec['seed'], spec['size_index'], spec['draw']])
    r, delay, draw = episode(spec['controller'], spec['x_dot0'], rng, faults, stand)
    t = None if r.recovery_time is None else r.recovery_time + delay
    return {'recovered': bool(r.recovered), 'fallen': bool(r.fallen), 'recovery_time_s': t,
            'peak_pitch_rad': float(r.peak_pitch), **flatten(draw, 'fault_')}


def limit_episode(spec: dict) -> dict:
    """Return the largest push ``x_dot0`` [m/s] recovered without faults (bisection)."""
    from hip_reflex.control.control_defaults import IDENTIFIED
    lo, hi = 0.0, IDENTIFIED.phi
    for _ in range(spec['iterations']):
        mid = 0.5 * (lo + hi)
        r = episode(spec['controller'], mid, np.random.default_rng(0), NO_FAULTS)[0]
        lo, hi = (mid, hi) if r.recovered else (lo, mid)
    return {'limit': lo}


def montecarlo_specs(limit, draws, seed, fractions=FRACTIONS, controllers=CONTROLLERS):
    """
    Return the episode specs: push size ``i``, draw ``k``, controller ``j``.

    Parameters
    ----------
    limit : float
        Fault-free limit ``x_dot0`` [m/s] the fractions refer to.
    draws : int
        Fault draws per push size (each played by every controller).
    seed : int
        Base seed.
    fractions : sequence of float
        Push sizes as fractions of ``limit``.
    controllers : sequence of str
        Keys of :data:`LABELS`.

    """
    if not (isinstance(limit, (int, float)) and math.isfinite(limit) and limit > 0.0):
        raise SweepError(f'limit must be finite and > 0, got {limit!r}')
    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
        raise SweepError(f'draws (--episodes) must be an int >= 1, got {draws!r}')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f'seed must be an int >= 0, got {seed!r}')
    for c in controllers:
        config_of(c)
    specs = []
    for i, fraction in enumerate(fractions):
        for k in range(draws):
            for j, c in enumerate(controllers):
                specs.append({'episode': (i * draws + k) * len(controllers) + j,
                              'fraction': float(fraction), 'size_index': i, 'draw': k,
                              'controller': c, 'x_dot0': float(fraction * limit),
                              'seed': seed})
    return specs


def parameters_of(limit, draws, seed, fractions, controllers, faults, stand=0.0):
    """Return what defines a Monte Carlo sweep (its store's ``sweep.json``)."""
    params = {'sweep': 'montecarlo', 'limit': limit, 'draws': draws, 'seed': seed,
              'fractions': list(fractions), 'controllers': list(controllers),
              'faults': asdict(faults), 'duration_s': DURATION, 'hold_s': HOLD}
    if stand:  # (absent: the push at reset, as the stores written before it)
        params['stand_s'] = stand
    return params


def wilson(successes, n):
    """Return the Wilson 95 % interval of a binomial proportion."""
    from scipy.stats import binomtest
    ci = binomtest(successes, n).proportion_ci(confidence_level=0.95, method='wilson')
    return float(ci.low), float(ci.high)


def summarise(records):
    """Per push size and controller: rate, Wilson interval, falls, errors, recovery times."""
    groups = {}
    for r in records:
        groups.setdefault((r['fraction'], r['controller']), []).append(r)
    table = []
    for (fraction, controller), runs in sorted(groups.items()):
        n = len(runs)
        ok = sum(bool(r.get('recovered')) for r in runs)
        times = [r['recovery_time_s'] for r in runs if r.get('recovered')]
        low, high = wilson(ok, n)
        table.append({
            'fraction': fraction, 'x_dot0': runs[0]['x_dot0'], 'controller': controller,
            'recovered': ok, 'n': n, 'rate': ok / n, 'ci_low': low, 'ci_high': high,
            'falls': sum(bool(r.get('fallen')) for r in runs),
            'errors': sum(bool(r.get('error')) for r in runs),
            'median_time': float(np.median(times)) if times else None,
            'p90_time': float(np.percentile(times, 90)) if times else None})
    return table


def targets(table, baselines=('lqr_fixed', 'lqr')):
    """
    Check the robustness targets on a :func:`summarise` table.

    For each closed-loop reflex in the table (``closed_loop`` and its
    variants of :data:`VARIANTS`, such as ``closed_loop_payload``) and each of
    :data:`TARGETS` (pooled over the push sizes up to the fraction): ``met``
    if the rate reaches it, ``ci_low_met`` if the Wilson lower bound does;
    then, per baseline present, whether that reflex never recovers fewer
    pushes at any push size.
    """
    rows = {(r['fraction'], r['controller']): r for r in table}
    fractions = sorted({r['fraction'] for r in table})
    present = {r['controller'] for r in table}
    out = []
    reflexes = [c for c in LABELS  # closed_loop, and the variants that change only a setting
                if VARIANTS.get(c, (c,))[0] == 'closed_loop' and c in present]
    for reflex in reflexes:
        out.extend(_reflex_targets(rows, fractions, reflex, baselines))
    return out


def _reflex_targets(rows, fractions, reflex, baselines):
    """Return the rows of :func:`targets` for one reflex controller key."""
    label = LABELS[reflex]
    out = []
    for bound, rate in TARGETS:
        sel = [rows[(f, reflex)] for f in fractions
               if f <= bound + 1e-9 and (f, reflex) in rows]
        if not sel:
            continue
        ok = sum(r['recovered'] for r in sel)
        n = sum(r['n'] for r in sel)
        low, high = wilson(ok, n)
        out.append({'target': f'{label} recovers >= {rate:.0%} of pushes up to '
                              f'{bound:.0%} of its fault-free limit',
                    'met': ok / n >= rate, 'ci_low_met': low >= rate,
                    'detail': f'{ok}/{n} = {ok / n:.3f} (95 % CI {low:.3f}-{high:.3f})'})
    for baseline in baselines:
        common = [f for f in fractions if (f, reflex) in rows and (f, baseline) in rows]
        if not common:
            continue
        worse = [f for f in common if rows[(f, reflex)]['recovered']
                 < rows[(f, baseline)]['recovered']]
        out.append({'target': f'{label} never recovers fewer pushes than the '
                              f'{LABELS[baseline]}',
                    'met': not worse, 'ci_low_met': None,
                    'detail': 'fewer at fractions ' + ', '.join(
                        f'{f:.2f} ({rows[(f, reflex)]["recovered"]} vs '
                        f'{rows[(f, baseline)]["recovered"]})' for f in worse)
                    if worse else 'at no push size'})
    return out
