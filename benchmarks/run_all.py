"""
Run every benchmark and write docs/benchmarks.md and docs/benchmarks.json.

Each `benchmarks/bench_*.py` is a script that accepts `--json PATH` and writes
its results there as a JSON object. Scalars are listed; a list of flat dicts
under any key is rendered as a table. The machine (CPU model, core count,
Python) is named at the top, because every figure depends on it.
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import tempfile

from machine import cpu_model


HERE = Path(__file__).resolve().parent
DOCS = HERE.parent / 'docs'


def machine():
    """Describe the machine the figures were measured on."""
    return {
        'cpu': cpu_model(),
        'cores': os.cpu_count(),
        'python': platform.python_version(),
        'system': f'{platform.system()} {platform.release()}',
        'date_utc': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M'),
    }


def render(name, result):
    """Render one benchmark's JSON object as a markdown section."""
    lines = [f'## {result.get("title", name)}', '']
    if result.get('command'):
        lines += [f'Command: `{result["command"]}`', '']
    scalars = {k: v for k, v in result.items()
               if k not in ('title', 'command', 'notes') and not isinstance(v, (list, dict))}
    if scalars:
        lines += ['| quantity | value |', '|---|---|']
        lines += [f'| {k} | {_fmt(v)} |' for k, v in scalars.items()]
        lines.append('')
    for key, value in result.items():
        if isinstance(value, list) and value and all(isinstance(r, dict) for r in value):
            columns = list(dict.fromkeys(c for row in value for c in row))
            lines += [f'**{key}**', '', '| ' + ' | '.join(columns) + ' |',
                      '|' + '---|' * len(columns)]
            lines += ['| ' + ' | '.join(_fmt(row.get(c, '')) for c in columns) + ' |'
                      for row in value]
            lines.append('')
    if result.get('notes'):
        lines += [str(result['notes']), '']
    return lines


def _fmt(value):
    if isinstance(value, float):
        return f'{value:.4g}'
    return str(value)


def main(argv=None):
    """Run the benchmarks (all, or those named) and write the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('names', nargs='*',
                        help='benchmark stems, e.g. bench_solver (rerun these, keep the rest)')
    parser.add_argument('--out', type=Path, default=DOCS / 'benchmarks.md')
    parser.add_argument('--from-json', action='append', default=[], metavar='NAME=PATH',
                        help="take benchmark NAME's result from PATH (written by its own "
                        '--json in a run of that script) instead of running it')
    args = parser.parse_args(argv)
    given = dict(item.split('=', 1) for item in args.from_json)
    scripts = sorted(HERE.glob('bench_*.py'))
    if args.names or given:
        scripts = [s for s in scripts if s.stem in args.names and s.stem not in given]
    results, failed = {}, []
    previous = args.out.with_suffix('.json')
    if (args.names or given) and previous.exists():
        # Named benchmarks only: keep the other results of the last full run.
        results = json.loads(previous.read_text()).get('results', {})
    for name, path in given.items():
        results[name] = json.loads(Path(path).read_text())
    with tempfile.TemporaryDirectory() as tmp:
        for script in scripts:
            print(f'[bench] {script.stem} ...', flush=True)
            out = Path(tmp) / f'{script.stem}.json'
            run = subprocess.run([sys.executable, str(script), '--json', str(out)],
                                 timeout=3600)
            if run.returncode != 0 or not out.exists():
                failed.append(script.stem)
                continue
            results[script.stem] = json.loads(out.read_text())
    report = {'machine': machine(), 'results': results, 'failed': failed}
    lines = ['# Benchmarks', '',
             'Written by `make bench` (`benchmarks/run_all.py`); do not edit by hand.', '',
             '| machine | |', '|---|---|']
    lines += [f'| {k} | {v} |' for k, v in report['machine'].items()]
    lines.append('')
    for name, result in results.items():
        lines += render(name, result)
    if failed:
        lines += ['## Failed', '', ', '.join(failed), '']
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text('\n'.join(lines))
    args.out.with_suffix('.json').write_text(json.dumps(report, indent=2) + '\n')
    print(f'[bench] wrote {args.out} and {args.out.with_suffix(".json")}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
