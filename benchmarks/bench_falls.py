"""
Falls in real time: every one ends on the ground, none blows the simulation up.

One launch (:func:`hip_reflex.eval.live_trial.run_session`, real time by default):
``--falls`` pushes far beyond the capture limit (``--push`` m/s through the
CoM), each on a robot that has stood for 3 s; after each fall the robot lies
on the ground for ``--on-ground`` seconds with the reflex still running (the
blow-ups happened there), then the observer resets the simulator, as a user
would.  A last small push checks that the
reflex still recovers.  Reported: falls, the largest CoM speed and height in
the published ground truth over the whole session (a blow-up showed 50-90 m/s
and 42-522 m before the runaway guard), the runaways the simulator caught and
reset (``/diagnostics``), and whether both processes exited cleanly.

Usage::

    python benchmarks/bench_falls.py [--falls 50] [--mode realtime] [--json out.json]
"""

import argparse
import json
import math
import os
from pathlib import Path
import sys
import time

from machine import cpu_model


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--falls', type=int, default=50)
    parser.add_argument('--push', type=float, default=0.6, help='delta x_dot [m/s]')
    parser.add_argument('--mode', default='realtime')
    parser.add_argument('--on-ground', type=float, default=3.0,
                        help='time the fallen robot lies on the ground before the reset [s]')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    from hip_reflex.eval.live_trial import Push, run_session
    started = time.monotonic()
    pushes = [Push('impulse', args.push, 0.0)] * args.falls + [Push('impulse', 0.1, 0.0)]
    results = run_session(pushes, mode=args.mode, stand=3.0, after=2.5,
                          on_ground=args.on_ground)
    shared = results[0]
    runaways = shared.count('sim_bridge', 'runaways')
    result = {'title': f'Falls in {args.mode} mode: pushed far beyond the capture limit, '
                       'reset after each fall',
              'command': 'python benchmarks/bench_falls.py ' + ' '.join(sys.argv[1:]),
              'cpu': cpu_model(), 'cores': os.cpu_count(),
              'pushes': args.falls, 'falls': sum(r.fell for r in results[:-1]),
              'max_com_speed_m_s': round(shared.max_speed, 3),
              'max_com_height_m': round(shared.max_height, 3),
              'runaways_caught': 0 if math.isnan(runaways) else int(runaways),
              'recovered_after': results[-1].recovered, 'clean_exit': shared.clean_exit,
              'wall_s': round(time.monotonic() - started, 1)}
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
