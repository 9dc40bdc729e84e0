"""
Seeded random search of the LQR weights for a fair baseline.

The candidates, their score and the two stages are
:mod:`hip_reflex.eval.sweep_lqr`, run as a sweep on a local Dask cluster
(``sweep lqr``); this script writes the log as JSON.

    PYTHONPATH=. .venv/bin/python benchmarks/search_lqr.py --samples 40 [--json out.json]
"""

import argparse
import json
from pathlib import Path
import tempfile

from hip_reflex.eval.sweep_engine import sweep_client
from hip_reflex.eval.sweep_lqr import run_lqr_search


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=40)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--refine', type=int, default=12,
                        help='local samples around the best (log step 0.25)')
    parser.add_argument('--start', default=None,
                        help='extra candidate q_x,q_xd,q_th,q_thd (R = 1), e.g. a previous best')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--out', default=None, help='sweep directory (default: a temporary one)')
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    start = None if not args.start else tuple(float(v) for v in args.start.split(','))
    with tempfile.TemporaryDirectory() as tmp, sweep_client(args.workers) as client:
        result, summary = run_lqr_search(client, Path(args.out or tmp), args.samples,
                                         args.refine, args.seed, start)
    print(f'{len(result.records)} candidates in {result.wall_s:.0f} s')
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump({'best': summary['best'], 'log': result.records, 'seed': args.seed},
                      handle, indent=1, default=str)


if __name__ == '__main__':
    main()
