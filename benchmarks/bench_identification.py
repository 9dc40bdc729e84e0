"""
The online identification's model gate: false closes and true closes, in the user's protocol.

False closes: the nominal robot (the simulator as configured, the reflex's
``lipfm.*`` as shipped) stands for ``--stand`` seconds (60 by default) and is
then pushed (the paper's UTB push as an impulse, then the STB push as a
wrench); every close of the gate (``model_gate_closed`` of
``primitive_generator`` in ``/diagnostics``) is a false one.  True closes: a
robot whose trunk mass, trunk pitch inertia or CoM height is 20 % off the
model (the simulator's ``robot.*``; the reflex is not told) stands for
``--stand-faulty`` seconds and gets the same pushes; the gate should close.
Each in real time and in lockstep (:func:`hip_reflex.eval.live_trial.run_session`).

Usage::

    python benchmarks/bench_identification.py [--stand 60] [--sessions 2] [--json out.json]
"""

import argparse
import json
import math
import os
from pathlib import Path
import sys
import time

from machine import cpu_model

#: The model errors of the true-close rows: simulator parameter, factor.
FAULTS = (('robot.trunk_mass', 0.8), ('robot.trunk_mass', 1.2),
          ('robot.trunk_pitch_inertia', 0.8), ('robot.trunk_pitch_inertia', 1.2),
          ('robot.com_height', 0.8), ('robot.com_height', 1.2))


def _closes(results):
    value = results[0].count('primitive_generator', 'model_gate_closed')
    return 0 if math.isnan(value) else int(value)


def run(stand: float, stand_faulty: float, sessions: int, modes):
    """Return the result rows."""
    from hip_reflex.eval.live_trial import PAPER_PUSHES, run_session
    from sim_bridge.config import SimConfig
    nominal = SimConfig().to_dict()['robot']
    pushes = [PAPER_PUSHES['UTB'], PAPER_PUSHES['STB wrench']]
    rows = []
    for mode in modes:
        closes, recovered, total = 0, 0, 0
        started = time.monotonic()
        for _ in range(sessions):
            results = run_session(pushes, mode=mode, stand=stand, after=3.5)
            closes += _closes(results)
            recovered += sum(r.recovered for r in results)
            total += len(results)
        rows.append({'robot': 'nominal', 'mode': mode, 'sessions': sessions,
                     'stand_s': stand, 'gate_closes': closes,
                     'false_close_rate': closes / sessions,
                     'recovered': f'{recovered}/{total}',
                     'wall_s': round(time.monotonic() - started, 1)})
        print(rows[-1], flush=True)
        for name, factor in FAULTS:
            started = time.monotonic()
            value = nominal[name.split('.', 1)[1]] * factor
            results = run_session(pushes, mode=mode, stand=stand_faulty, after=3.5,
                                  sim_params={name: value})
            rows.append({'robot': f'{name} x{factor:g}', 'mode': mode, 'sessions': 1,
                         'stand_s': stand_faulty, 'gate_closes': _closes(results),
                         'false_close_rate': None,
                         'recovered': f'{sum(r.recovered for r in results)}/{len(results)}',
                         'wall_s': round(time.monotonic() - started, 1)})
            print(rows[-1], flush=True)
    return rows


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--stand', type=float, default=60.0, help='nominal robot [s]')
    parser.add_argument('--stand-faulty', type=float, default=5.0, help='faulty robot [s]')
    parser.add_argument('--sessions', type=int, default=2, help='nominal sessions per mode')
    parser.add_argument('--modes', default='realtime,lockstep')
    parser.add_argument('--json', type=Path)
    args = parser.parse_args(argv)
    rows = run(args.stand, args.stand_faulty, args.sessions,
               [m for m in args.modes.split(',') if m])
    nominal = [r for r in rows if r['robot'] == 'nominal']
    faulty = [r for r in rows if r['robot'] != 'nominal']
    result = {'title': 'Model gate of the online identification: false and true closes '
                       '(standing, then pushed)',
              'command': 'python benchmarks/bench_identification.py ' + ' '.join(sys.argv[1:]),
              'cpu': cpu_model(), 'cores': os.cpu_count(),
              'false_closes': sum(r['gate_closes'] for r in nominal),
              'nominal_sessions': sum(r['sessions'] for r in nominal),
              'true_close_rate': (sum(r['gate_closes'] > 0 for r in faulty) / len(faulty)
                                  if faulty else None),
              'table': rows,
              'notes': 'Pushes: the paper UTB impulse (0.2 m/s, 0.5 rad/s), then the STB '
                       'push as a 0.1 s wrench (hip_reflex.eval.live_trial.PAPER_PUSHES). A close '
                       'is counted in '
                       'primitive_generator diagnostics (model_gate_closed).'}
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
