"""
Capture maps: the recoverable region per controller, model and SEA simulation.

The model grid, the SEA episodes (one per grid point, run as a sweep on a
local Dask cluster) and the figure are :mod:`hip_reflex.eval.sweep_capture`;
this script is ``sweep maps`` with a temporary directory unless ``--out``.
Writes a PNG (``--png``) and JSON (``--json``).

    PYTHONPATH=. .venv/bin/python benchmarks/capture_maps.py --n 9 --png docs/img/capture_maps.png
"""

import argparse
import json
from pathlib import Path
import tempfile

from hip_reflex.eval.sweep_capture import CONTROLLERS, plot_maps, run_maps
from hip_reflex.eval.sweep_engine import sweep_client


def main():
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--n', type=int, default=9, help='SEA grid points per axis')
    parser.add_argument('--n-model', type=int, default=121, help='model grid points per axis')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--out', default=None, help='sweep directory (default: a temporary one)')
    parser.add_argument('--png', default=None)
    parser.add_argument('--json', default=None)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, sweep_client(args.workers) as client:
        result, out, grids = run_maps(client, Path(args.out or tmp), args.n, args.n_model)
    for plane, info in out['planes'].items():
        sim = info['sim']
        print(f'{plane}: model area {info["model_area"]:.4g}; ' + ', '.join(
            f'{c} {sim[c]["area"]:.4g}' for c in CONTROLLERS) + '; ratios ' + ', '.join(
            f'{k} {v:.2f}' for k, v in info['ratios'].items()))
    out['seconds'] = result.wall_s
    print(f'{len(result.records)} episodes in {out["seconds"]:.0f} s ({result.errors} errors, '
          f'counted as not recovered)')
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump(out, handle, indent=1)
    if args.png:
        plot_maps(out, grids, args.png)


if __name__ == '__main__':
    main()
