"""
Resident memory and CPU share of ``reflex_node`` and ``sim_bridge`` at 1 kHz.

Starts the ``sim_bridge`` executable in ``realtime`` mode (1 kHz state, paced
by the wall clock, like a robot) and ``reflex_node`` (installed executables,
or ``python -c`` on their entry points), lets them run ``--warmup`` seconds,
then samples ``/proc/<pid>/stat`` (user + system time) and
``/proc/<pid>/status`` (VmRSS) of both processes (and their children) every
``--interval`` seconds for ``--seconds``.  CPU share is CPU time over wall
time (100 % = one core); medians and maxima over the samples.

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

from machine import cpu_model


REPO = Path(__file__).resolve().parents[1]
TICKS = os.sysconf('SC_CLK_TCK')


def _argv(name: str, module: str):
    try:
        from ament_index_python.packages import get_package_prefix
        exe = Path(get_package_prefix('hip_reflex')) / 'lib' / 'hip_reflex' / name
        if os.access(exe, os.X_OK):
            return [str(exe)]
    except (ImportError, LookupError, OSError, ValueError):
        pass
    return [sys.executable, '-c', f'import sys; from {module} import main; sys.exit(main())']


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


def _cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def _rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return 0.0


def _sample(pgid: int):
    cpu, rss = 0.0, 0.0
    for pid in _group_pids(pgid):
        try:
            cpu += _cpu_seconds(pid)
            rss += _rss_mb(pid)
        except (OSError, IndexError, ValueError):
            pass
    return cpu, rss


def run(seconds: float, warmup: float, interval: float):
    """Run both executables; return the result dict."""
    tmp = Path(tempfile.mkdtemp(prefix='bench_resources_'))
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (env.get('PYTHONPATH', ''), str(REPO)) if p)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    commands = {
        'sim_bridge': _argv('sim_bridge', 'sim_bridge.node')
        + ['--ros-args', '-p', 'mode:=realtime'],
        'reflex_node': _argv('reflex_node', 'hip_reflex.nodes.reflex_node')
        + ['--ros-args', '-p', 'use_sim_time:=true'],
    }
    procs = {}
    try:
        for name, argv in commands.items():
            with open(tmp / f'{name}.log', 'wb') as log:
                procs[name] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                               start_new_session=True, env=env)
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
    rows = []
    for name, values in samples.items():
        cpu = [c for c, _ in values]
        rss = [r for _, r in values]
        rows.append({'process': name, 'cpu_median_pct': round(statistics.median(cpu), 1),
                     'cpu_max_pct': round(max(cpu), 1),
                     'rss_median_mb': round(statistics.median(rss), 1),
                     'rss_max_mb': round(max(rss), 1), 'samples': len(values)})
    return {'title': 'Resident memory and CPU share at 1 kHz (sim_bridge realtime + '
                     'reflex_node)',
            'command': 'python benchmarks/bench_resources.py ' + ' '.join(sys.argv[1:]),
            'cpu': cpu_model(), 'cores': os.cpu_count(), 'seconds': seconds,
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
        print(f'  {row["process"]:<12} CPU median {row["cpu_median_pct"]:5.1f} % (max '
              f'{row["cpu_max_pct"]:5.1f} %), RSS median {row["rss_median_mb"]:6.1f} MB')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
