"""
CPU share and resident memory of ``reflex_node`` and ``sim_bridge`` at 1 kHz.

Per phase (:data:`PHASES`: the reflex's executor, rclpy's EventsExecutor or
SingleThreadedExecutor), starts the ``sim_bridge`` executable in ``realtime``
mode (1 kHz state, paced by the wall clock, like a robot) and ``reflex_node``
(installed executables, or ``python -c`` on their entry points; the launch
file's YAML and ``use_sim_time``), lets them run ``--warmup`` seconds, then
samples ``/proc/<pid>/stat`` (user + system time) and ``/proc/<pid>/status``
(VmRSS) of each process (and its children) every ``--interval`` seconds for
``--seconds``.  Right after, in the same run, the same simulator drives the
bare echo of ``benchmarks/bare_echo.py`` with the same executor instead (the
floor: a Python node that takes JointState + Imu and publishes one
Float64MultiArray per sample, to a reliable subscriber in another process as
the reflex's go to the simulator).  The reflex and the echo run one after the
other, not together: each is measured in the graph a user runs (the
simulator and one controller), without a third busy process on two cores.
CPU share is CPU time over wall time (100 % = one core); medians and maxima
over the samples.
Budget: reflex_node <= 35 %, sim_bridge <= 50 %, set on a machine where the
echo's floor measured 23 % (:data:`FLOOR_AT_BUDGET`).  A share of one core
depends on the core: the same code measured 1.7 times more on this
benchmark's machine on another day.  So each share is also given as a ratio
to the echo measured with the same executor in the same run, next to the
budgets as ratios (35 / 23 and 50 / 23).

Usage::

    python benchmarks/bench_resources.py [--seconds 20] [--json out.json]
"""

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from hip_reflex.eval.installed import command, config_path, SOURCE_ROOT
from hip_reflex.eval.processes import cpu_seconds
from machine import cpu_model


REPO = Path(__file__).resolve().parents[1]


def _group_pids(pgid: int):
    """Pids of the process group (the venv's python re-execs itself once)."""
    pids = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid:
                pids.append(int(entry.name))
    return pids


def _rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return 0.0


def _sample(pgid: int):
    cpu, rss = 0.0, 0.0
    for pid in _group_pids(pgid):
        try:
            cpu += cpu_seconds(pid)
            rss += _rss_mb(pid)
        except (OSError, IndexError, ValueError):
            pass
    return cpu, rss


def _config(name: str) -> str:
    """Return the installed config file (the launch file's), or the source tree's."""
    path = config_path(name)
    if path is None:
        raise FileNotFoundError(f'config/{name} is neither installed nor in {SOURCE_ROOT}')
    return str(path)


#: The bare echo's CPU share [%] on the machine the budgets were set on (EventsExecutor).
FLOOR_AT_BUDGET = 23.0
BUDGET_PCT = {'reflex_node': 35.0, 'sim_bridge': 50.0}

#: The measured set-ups: the executor of reflex_node and of the bare echo beside it.
PHASES = (('events', 'EventsExecutor (default)'),
          ('single_threaded', 'SingleThreadedExecutor (before)'))


def _measure(commands, envs, seconds: float, warmup: float, interval: float, tmp: Path):
    """Start the processes, sample their CPU and RSS; return {name: [(cpu %, rss MB)]}."""
    procs = {}
    try:
        for name, argv in commands.items():
            with open(tmp / f'{name}.log', 'wb') as log:
                procs[name] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                               start_new_session=True, env=envs[name])
        time.sleep(warmup)
        for name, proc in procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f'{name} exited with {proc.returncode} (log in {tmp})')
        samples = {name: [] for name in procs}
        last = {name: (_sample(p.pid), time.monotonic()) for name, p in procs.items()}
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            time.sleep(interval)
            for name, proc in procs.items():
                (cpu, rss), now = _sample(proc.pid), time.monotonic()
                (cpu0, _), then = last[name]
                samples[name].append((100.0 * (cpu - cpu0) / (now - then), rss))
                last[name] = ((cpu, rss), now)
        return samples
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(2.0)


def run(seconds: float, warmup: float, interval: float):
    """
    Run each phase of :data:`PHASES`; return the result dict.

    A phase runs, as ``ros2 launch hip_reflex sim_push_recovery.launch.py``
    does, ``sim_bridge`` (realtime, ``config/sim.yaml``) and ``reflex_node``
    (``config/reflex.yaml``, ``use_sim_time``), plus the bare echo
    (``benchmarks/bare_echo.py``) on the same sensor stream: the floor of a
    Python node at 1 kHz, with the same executor as the reflex.
    """
    tmp = Path(tempfile.mkdtemp(prefix='bench_resources_'))
    base = dict(os.environ)
    base['PYTHONPATH'] = os.pathsep.join(p for p in (base.get('PYTHONPATH', ''), str(REPO))
                                         if p)
    base.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rows = []
    for executor, label in PHASES:
        env = dict(base, HIP_REFLEX_EXECUTOR=executor)
        # The echo commands no effort: held until a command, the simulator would take
        # no physics step and its floor would be another one.
        simulator = {'sim_bridge': command('sim_bridge', 'sim_bridge.node')
                     + ['--ros-args', '--params-file', _config('sim.yaml'),
                        '-p', 'mode:=realtime', '-p', 'hold_until_command:=false']}
        setups = (
            {**simulator, 'reflex_node': command('reflex_node', 'hip_reflex.nodes.reflex_node')
             + ['--ros-args', '--params-file', _config('reflex.yaml'),
                '-p', 'use_sim_time:=true']},
            {**simulator,
             'bare_echo': [sys.executable, str(Path(__file__).with_name('bare_echo.py')),
                           '--executor', executor],
             # The echo's subscriber in another process (the reflex's is the simulator).
             'echo_sink': [sys.executable, str(Path(__file__).with_name('bare_echo.py')),
                           '--sink']})
        for commands in setups:
            # The simulator always runs on the default executor: only the reflex and
            # the echo change from one phase to the next.
            envs = {name: (base if name in ('sim_bridge', 'echo_sink') else env)
                    for name in commands}
            samples = _measure(commands, envs, seconds, warmup, interval, tmp)
            for name, values in samples.items():
                if name == 'echo_sink':
                    continue  # the floor's other end, not measured
                cpu = [c for c, _ in values]
                rss = [r for _, r in values]
                partner = 'reflex_node' if 'reflex_node' in commands else 'bare_echo'
                rows.append({'phase': label, 'executor': executor,
                             'process': f'sim_bridge ({partner})' if name == 'sim_bridge'
                             else name,
                             'cpu_median_pct': round(statistics.median(cpu), 1),
                             'cpu_max_pct': round(max(cpu), 1),
                             'rss_median_mb': round(statistics.median(rss), 1),
                             'rss_max_mb': round(max(rss), 1), 'samples': len(values)})
        phase_rows = [r for r in rows if r['executor'] == executor]
        floor = next(r['cpu_median_pct'] for r in phase_rows if r['process'] == 'bare_echo')
        for row in phase_rows:
            row['ratio_to_floor'] = round(row['cpu_median_pct'] / floor, 2)
    return {'title': 'CPU share and resident memory at 1 kHz (sim_bridge realtime with '
                     'reflex_node, then with a bare echo, per executor)',
            'command': 'python benchmarks/bench_resources.py ' + ' '.join(sys.argv[1:]),
            'cpu': cpu_model(), 'cores': os.cpu_count(), 'seconds': seconds,
            'budget_pct': BUDGET_PCT, 'floor_at_budget_pct': FLOOR_AT_BUDGET,
            'budget_ratio_to_floor': {k: round(v / FLOOR_AT_BUDGET, 2)
                                      for k, v in BUDGET_PCT.items()},
            'load_average_1min': round(os.getloadavg()[0], 2), 'processes': rows}


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='measured time [s]')
    parser.add_argument('--warmup', type=float, default=8.0, help='start-up time [s]')
    parser.add_argument('--interval', type=float, default=1.0, help='sampling period [s]')
    parser.add_argument('--json', type=Path, help='write the result here')
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.interval <= 0 or args.warmup < 0:
        parser.error('--seconds and --interval must be > 0, --warmup >= 0')
    result = run(args.seconds, args.warmup, args.interval)
    print(f'{result["title"]}\nCPU: {result["cpu"]} ({result["cores"]} cores), load '
          f'{result["load_average_1min"]}')
    for row in result['processes']:
        print(f'  {row["phase"]:<32} {row["process"]:<12} CPU median '
              f'{row["cpu_median_pct"]:5.1f} % (max {row["cpu_max_pct"]:5.1f} %), RSS median '
              f'{row["rss_median_mb"]:6.1f} MB, {row["ratio_to_floor"]:.2f} x the echo')
    print(f'Budget: {result["budget_pct"]} % of a core, as ratios to the echo '
          f'{result["budget_ratio_to_floor"]}')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
