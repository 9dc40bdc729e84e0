"""
The sweep runner: same episodes whatever the workers, resume, crashes recorded, the executable.

Small Monte Carlo sweeps (4 episodes of 2 controllers) on a local Dask
cluster through :func:`hip_reflex.eval.sweep_cli.main`, no ROS.
"""

import csv
from functools import partial
import json
import os
import shutil
import subprocess

from hip_reflex.eval.faults import NO_FAULTS
from hip_reflex.eval.sweep_cli import main
from hip_reflex.eval.sweep_engine import probe_episode, run_sweep, sweep_client, SweepError
from hip_reflex.eval.sweep_montecarlo import (config_of, LABELS, montecarlo_episode, summarise,
                                              targets, wilson)
from hip_reflex.eval.sweep_store import (EPISODES_JSONL, EpisodeStore, flatten, SweepStoreError,
                                         WALL_COLUMNS)
import pytest

ARGS = ['montecarlo', '--episodes', '2', '--seed', '3', '--limit', '0.2758',
        '--fractions', '0.6', '--controllers', 'closed_loop,lqr_fixed', '--no-progress']


def _table(directory):
    """Return the rows of DIR/episodes.csv without the wall-clock columns."""
    with open(directory / 'episodes.csv') as handle:
        rows = list(csv.DictReader(handle))
    return [{k: v for k, v in row.items() if k not in WALL_COLUMNS} for row in rows]


def _summary(directory):
    return json.loads((directory / 'summary.json').read_text())


@pytest.fixture(scope='module')
def two_workers(tmp_path_factory):
    """Run the small sweep on 2 workers."""
    out = tmp_path_factory.mktemp('two') / 'sweep'
    assert main(ARGS + ['--workers', '2', '--out', str(out)]) == 0
    return out


def test_two_workers_and_one_give_the_same_episodes(two_workers, tmp_path):
    one = tmp_path / 'one'
    assert main(ARGS + ['--workers', '1', '--out', str(one)]) == 0
    rows = _table(two_workers)
    assert [int(r['episode']) for r in rows] == [0, 1, 2, 3]
    assert {'episode', 'recovered', 'recovery_time_s', 'error'} <= set(rows[0])
    assert all(r['error'] == '' for r in rows)
    assert _table(one) == rows
    # Common random numbers: both controllers of a draw play the same fault draw.
    assert rows[0]['fault_mass_scale'] == rows[1]['fault_mass_scale']
    assert rows[0]['fault_mass_scale'] != rows[2]['fault_mass_scale']
    assert _summary(one)['table'] == _summary(two_workers)['table']


def test_address_joins_a_running_scheduler(two_workers, tmp_path):
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=':0') as cluster:
        out = tmp_path / 'joined'
        assert main(ARGS + ['--address', cluster.scheduler_address, '--out', str(out)]) == 0
    assert _table(out) == _table(two_workers)


def test_a_rerun_computes_only_the_missing_episodes(two_workers, tmp_path):
    out = tmp_path / 'resumed'
    shutil.copytree(two_workers, out)
    store = out / EPISODES_JSONL
    lines = store.read_text().splitlines(keepends=True)
    assert len(lines) == 4
    # Interrupted: two episodes lost, the last line cut short mid-write.
    store.write_text(lines[0] + lines[2] + lines[3][:25])
    assert main(ARGS + ['--workers', '1', '--out', str(out)]) == 0
    summary = _summary(out)
    assert (summary['computed'], summary['skipped']) == (2, 2)
    assert _table(out) == _table(two_workers)
    # Nothing left to do: a third run computes nothing.
    assert main(ARGS + ['--workers', '1', '--out', str(out)]) == 0
    assert (_summary(out)['computed'], _summary(out)['skipped']) == (0, 4)


def test_a_rerun_with_other_parameters_is_refused(two_workers, tmp_path):
    out = tmp_path / 'other'
    shutil.copytree(two_workers, out)
    args = [a if a != '3' else '4' for a in ARGS]  # another seed
    assert main(args + ['--workers', '1', '--out', str(out)]) == 2
    with pytest.raises(SweepStoreError, match='seed'):
        EpisodeStore(out, {**json.loads((out / 'sweep.json').read_text()), 'seed': 4})


def test_a_crashing_episode_is_recorded_with_its_error(tmp_path):
    nan = {'episode': 1, 'fraction': 0.5, 'size_index': 0, 'draw': 0,
           'controller': 'closed_loop', 'x_dot0': float('nan'), 'seed': 0}
    with sweep_client(workers=1) as client:
        probes = run_sweep(client, probe_episode,
                           [{'episode': i, 'fail': i == 2} for i in range(5)],
                           tmp_path / 'probe', {'sweep': 'probe'}, progress=False)
        crash = run_sweep(client, partial(montecarlo_episode, faults=NO_FAULTS), [nan],
                          tmp_path / 'nan', {'sweep': 'nan'}, progress=False)
    assert probes.errors == 1 and probes.computed == 5
    assert [r.get('value') for r in probes.records] == [0, 1, None, 9, 16]
    assert 'fails on purpose' in probes.records[2]['error']
    assert crash.errors == 1
    assert 'Push.dx_dot must be a finite number' in crash.records[0]['error']


def test_specs_and_settings_are_checked(tmp_path):
    with pytest.raises(SweepError, match='workers'):
        with sweep_client(workers=0):
            pass
    with pytest.raises(SweepStoreError, match='episode'):
        EpisodeStore(tmp_path, {}).append({'episode': 'one'})
    assert flatten({'a': [1, 2], 'b': {'c': 3}}, 'f_') == {'f_a_0': 1, 'f_a_1': 2, 'f_b_c': 3}


def test_the_sweep_executable_is_installed_and_answers_help():
    from hip_reflex.eval.installed import executable
    if not os.environ.get('HIP_REFLEX_REQUIRE_INSTALL'):
        pytest.importorskip('ament_index_python')
    try:
        path = executable('sweep')
    except (LookupError, OSError, ImportError, ValueError):
        if os.environ.get('HIP_REFLEX_REQUIRE_INSTALL'):
            raise
        pytest.skip('no colcon install')
    assert path.endswith('/lib/hip_reflex/sweep')
    top = subprocess.run([path, '--help'], capture_output=True, text=True, timeout=60)
    assert top.returncode == 0, top.stderr
    assert 'usage: sweep' in top.stdout
    for sub in ('montecarlo', 'maps', 'margin', 'lqr', 'size'):
        assert sub in top.stdout
    mc = subprocess.run([path, 'montecarlo', '--help'], capture_output=True, text=True,
                        timeout=60)
    assert mc.returncode == 0, mc.stderr
    assert '--episodes' in mc.stdout and '--address' in mc.stdout


def test_every_controller_key_has_a_config_and_the_payload_variant_turns_the_estimate_on():
    for key in LABELS:
        config_of(key)
    assert config_of('closed_loop_payload').payload.enabled
    assert not config_of('closed_loop').payload.enabled
    assert config_of('closed_loop_payload').controller == config_of('closed_loop').controller
    with pytest.raises(SweepError, match='controller'):
        config_of('closed_loop_payloads')


def test_the_users_protocol_stands_then_pushes_and_times_recovery_from_the_push(
        two_workers, tmp_path):
    spec = {'episode': 0, 'fraction': 0.5, 'size_index': 0, 'draw': 0,
            'controller': 'closed_loop', 'x_dot0': 0.1, 'seed': 0}
    at_reset = montecarlo_episode(spec, NO_FAULTS)
    standing = montecarlo_episode(spec, NO_FAULTS, stand=1.5)
    assert at_reset['recovered'] and standing['recovered']
    assert 0.3 < standing['recovery_time_s'] < 3.0  # from the push at 1.5 s, not from 0
    assert abs(standing['recovery_time_s'] - at_reset['recovery_time_s']) < 0.5
    out = tmp_path / 'standing'
    assert main(ARGS + ['--stand', '1.5', '--workers', '1', '--out', str(out)]) == 0
    assert _summary(out)['parameters']['stand_s'] == 1.5
    assert 'stand_s' not in _summary(two_workers)['parameters']  # the push at reset
    with pytest.raises(SystemExit):
        main(ARGS + ['--stand', '-1', '--out', str(tmp_path / 'bad')])


def _records(fraction, controller, recovered, n):
    return [{'fraction': fraction, 'x_dot0': fraction, 'controller': controller,
             'recovered': k < recovered, 'fallen': False, 'recovery_time_s': 1.0}
            for k in range(n)]


def test_targets_pool_the_push_sizes_for_every_reflex_and_compare_with_the_baseline():
    records = (_records(0.25, 'closed_loop', 300, 300) + _records(0.5, 'closed_loop', 299, 300)
               + _records(0.8, 'closed_loop', 200, 300)
               + _records(0.25, 'closed_loop_payload', 118, 300)
               + _records(0.5, 'closed_loop_payload', 88, 300)
               + _records(0.25, 'lqr_fixed', 250, 300) + _records(0.5, 'lqr_fixed', 100, 300))
    rows = {r['target']: r for r in targets(summarise(records))}
    half = rows['closed-loop reflex recovers >= 99% of pushes up to 50% of its fault-free limit']
    low, high = wilson(599, 600)  # the one failure 600 episodes allow (docs/robustness.md 4.4)
    assert half['met'] and half['ci_low_met'] and low >= 0.99
    assert half['detail'] == f'599/600 = {599 / 600:.3f} (95 % CI {low:.3f}-{high:.3f})'
    eight = rows['closed-loop reflex recovers >= 90% of pushes up to 80% of its fault-free limit']
    assert not eight['met'] and eight['detail'].startswith('799/900 ')
    # The payload variant gets its own rows (only the sizes it has), and its
    # comparison with the baseline names the sizes where it recovers fewer.
    label = LABELS['closed_loop_payload']
    payload = rows[f'{label} recovers >= 99% of pushes up to 50% of its fault-free limit']
    assert not payload['met'] and payload['detail'].startswith('206/600 ')
    assert f'{label} recovers >= 90% of pushes up to 80% of its fault-free limit' in rows
    versus = rows[f'{label} never recovers fewer pushes than the {LABELS["lqr_fixed"]}']
    assert not versus['met']
    assert versus['detail'] == 'fewer at fractions 0.25 (118 vs 250), 0.50 (88 vs 100)'
    assert rows[f'closed-loop reflex never recovers fewer pushes than the '
                f'{LABELS["lqr_fixed"]}']['detail'] == 'at no push size'
    assert not any(LABELS['lqr'] in t for t in rows)  # no baseline row without its runs
