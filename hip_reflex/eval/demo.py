"""
``push_demo`` (and ``make demo``): the paper's push experiments through the ROS graph.

For each of the paper's section 5 scenarios (STB push, ATB trunk pitch, UTB push) and
each controller (closed-loop reflex, the paper's open-loop primitive + LQR,
the tuned LQR alone, and the Pratt single bang on the STB push; the table is
:mod:`hip_reflex.eval.scenarios`), it runs ``sim_bridge`` in lockstep and
``reflex_node`` as processes (:mod:`hip_reflex.eval.demo_graph`), records one rosbag2
bag directory per episode, and writes into the output directory (default ``demo_out``):

- ``report.md`` and ``report.html`` (self-contained, images inlined);
- ``<scenario>_phase.png`` and ``<scenario>_series.png`` (all controllers
  of a scenario over each other, like the paper's Figs. 8, 10, 12, 13);
- ``<scenario>_<controller>_snapshots.png``: the recorded ground truth
  replayed into a ROS-free ``BipedPlant`` (reset to the recorded CoM offset
  and trunk pitch at each frame time) and rendered, like Figs. 7, 9, 11;
- ``bags/<scenario>_<controller>/``: the episode's bag (``metadata.yaml`` and
  the ``.mcap``, as ``ros2 bag record -s mcap`` writes it; ``ros2 bag info``,
  ``ros2 bag play`` and Foxglove open it); ``logs/`` with the processes' output.

It prints one progress line per episode and ends with the summary table
and where the report is.  ``--gui`` opens the PyBullet GUI of the bridge
(needs a display).
"""

import argparse
import math
import os
from pathlib import Path
import sys
import time
from typing import List, Optional, Sequence

from hip_reflex.eval.episode import Episode, Push
from hip_reflex.eval.scenarios import CONTROLLERS, plan_runs, ScenarioError, SCENARIOS

DEFAULT_OUT = 'demo_out'
#: Simulated time after each push [s]: the slowest paper recovery (~2.7 s) + settling.
DEFAULT_DURATION = 4.0
#: Most snapshot frames per strip (two rows of eight).
MAX_FRAMES = 16


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``push_demo``."""
    parser = argparse.ArgumentParser(
        prog='push_demo', description=__doc__.split('\n\n')[0].strip('`" \n'),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='scenarios: ' + ', '.join(f'{k} ({s.push.describe()})'
                                         for k, s in SCENARIOS.items())
        + '\ncontrollers: ' + ', '.join(f'{k} ({c.label})' for k, c in CONTROLLERS.items()))
    parser.add_argument('--scenarios', nargs='+', metavar='NAME', choices=list(SCENARIOS),
                        help='scenarios to run (default: all)')
    parser.add_argument('--controllers', nargs='+', metavar='NAME',
                        choices=list(CONTROLLERS), help='controllers to run (default: all)')
    parser.add_argument('--push', nargs=4, type=float, metavar=('DX', 'DXDOT', 'DTHETADOT',
                                                                'PITCH'),
                        help='a custom push instead of the scenarios: CoM offset [m], CoM '
                        'velocity [m/s], trunk rate [rad/s], trunk pitch [rad]')
    parser.add_argument('--out', default=DEFAULT_OUT, help='output directory (default: '
                        f'{DEFAULT_OUT})')
    parser.add_argument('--duration', type=float, default=DEFAULT_DURATION,
                        help='simulated seconds after the push (default: '
                        f'{DEFAULT_DURATION})')
    parser.add_argument('--wall-limit', type=float, default=90.0,
                        help='longest wall-clock time of one episode [s] (default: 90)')
    parser.add_argument('--gui', action='store_true',
                        help='open the PyBullet GUI of the bridge (needs a display)')
    parser.add_argument('--inprocess', action='store_true',
                        help='run the nodes in this process instead of the installed '
                        'executables')
    parser.add_argument('--no-snapshots', action='store_true', help='skip the snapshot strips')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                        help="the simulator's mode (default: lockstep, deterministic)")
    parser.add_argument('--reset-push', action='store_true',
                        help="apply every push as the bridge's reset perturbation (a cold "
                        'start) instead of pushing the standing robot')
    return parser


def _omega() -> float:
    from hip_reflex.model.robot_model import RobotModel
    return float(RobotModel().lipfm_params().omega)


def render_snapshots(episode: Episode, plant, path: Path, interval: float) -> Optional[Path]:
    """
    Replay the episode's ground truth into ``plant`` and save a snapshot strip.

    Each frame resets the plant to the recorded CoM offset and trunk pitch
    (the legs in the height-held pose, feet at the recorded contact point)
    and renders it; frames stop where the robot fell beyond what a pose
    reset can show.  Returns None if there is nothing to show.
    """
    from sim_bridge.plant import PlantInputError
    from sim_bridge.snapshot import save_png, tile_frames
    if episode.t.size == 0:
        return None
    frames = []
    t = 0.0
    while len(frames) < MAX_FRAMES and t <= episode.t[-1] + 1e-9:
        k = int(min(episode.t.size - 1, max(0, round(float(
            (abs(episode.t - t)).argmin())))))
        try:
            plant.reset(x=float(episode.x[k]), theta=float(episode.theta[k]))
        except PlantInputError:
            break
        frames.append(plant.render(160, 240))
        t += interval
    if not frames:
        return None
    return save_png(tile_frames(frames, columns=8, gap=2), path)


def _progress(i: int, n: int, episode: Episode) -> str:
    from hip_reflex.eval.episode import measure, outcome
    m = measure(episode)
    rec = f'{m.recovery_time:.3f} s' if m.recovered else '-'
    case = episode.disturbance.get('case [1-8]')
    kind = episode.plan.kind if episode.plan is not None else '-'
    extra = f' ({episode.note})' if episode.note else ''
    return (f'[{i}/{n}] {episode.scenario:>6} {episode.controller:<14} '
            f'{outcome(episode, m):<11} recovery {rec:<9} case '
            f'{"-" if case is None else int(case)} {kind:<5} '
            f'peak |theta| {m.peak_theta:.3f} rad  wall {episode.wall_time:.1f} s{extra}')


def run_demo(scenarios: Optional[Sequence[str]] = None,
             controllers: Optional[Sequence[str]] = None, push: Optional[Push] = None,
             out_dir=DEFAULT_OUT, duration: float = DEFAULT_DURATION, wall_limit: float = 90.0,
             gui: bool = False, launch: str = 'subprocess', snapshots: bool = True,
             stream=sys.stdout, mode: str = 'lockstep',
             protocol: str = 'push') -> List[Episode]:
    """
    Run the demo and write its outputs; return the episodes (rclpy is initialised here).

    Raises
    ------
    ScenarioError
        For an unknown scenario or controller.

    """
    import rclpy
    from hip_reflex.eval.demo_graph import GraphEpisodeRunner, GraphOptions
    from hip_reflex.eval.plots import phase_portrait, time_series
    from hip_reflex.eval.report import summary_table, write_report
    runs = plan_runs(scenarios, controllers, push)
    out = Path(out_dir)
    (out / 'bags').mkdir(parents=True, exist_ok=True)
    omega = _omega()
    options = GraphOptions(duration=duration, wall_limit=wall_limit, launch=launch, gui=gui,
                           mode=mode, protocol=protocol)
    owns_rclpy = not rclpy.ok()
    if owns_rclpy:
        rclpy.init()
    episodes: List[Episode] = []
    started = time.monotonic()
    print(f'push_demo: {len(runs)} episodes through the ROS graph (sim_bridge {mode} + '
          f'reflex_node, ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}), '
          f'{duration:g} s each; output in {out}/', file=stream, flush=True)
    runner = GraphEpisodeRunner(options, out / 'logs')
    try:
        for i, run in enumerate(runs, 1):
            name = f'{run.scenario.key}_{run.controller.key}'
            episode = runner.run(run.scenario, run.controller, out / 'bags' / name,
                                 omega)
            if 'bag' in episode.files:
                episode.files['bag'] = os.path.relpath(episode.files['bag'], out)
            episodes.append(episode)
            print(_progress(i, len(runs), episode), file=stream, flush=True)
    finally:
        runner.close()
        if owns_rclpy:
            rclpy.try_shutdown()
    images = {}
    plant = None
    try:
        for scenario in dict.fromkeys(e.scenario for e in episodes):
            group = [e for e in episodes if e.scenario == scenario and e.t.size]
            if not group:
                continue
            title = f'{scenario}: {group[0].push.describe()}'
            phase = phase_portrait(group, out / f'{scenario}_phase.png', title)
            series = time_series(group, out / f'{scenario}_series.png', title)
            images[scenario] = [(f'{scenario}: phase portrait', phase.name),
                                (f'{scenario}: hip torque, trunk rate, trunk angle',
                                 series.name)]
            if not snapshots:
                continue
            if plant is None:
                from sim_bridge.plant import BipedPlant
                plant = BipedPlant()
            interval = SCENARIOS[scenario].snapshot_interval if scenario in SCENARIOS \
                else 0.08
            for e in group:
                path = render_snapshots(e, plant, out / f'{scenario}_{e.controller}'
                                        '_snapshots.png', interval)
                if path is not None:
                    e.files['snapshot'] = path.name
    finally:
        if plant is not None:
            plant.close()
    preamble = [
        f'Run on {time.strftime("%Y-%m-%d %H:%M:%S %Z")} through the ROS graph: `sim_bridge` '
        f'(SEA biped, {mode}) and `reflex_node` ({launch}), {duration:g} s of simulated time '
        'after each push. '
        + ('The robot stood for 3 s under the reflex and was pushed while running: the '
           'velocity change as an impulse on /sim_bridge/impulse; the ATB trunk pitch (a '
           "state, not a push) as the bridge's reset perturbation."
           if protocol == 'push' else
           "Every push applied as the bridge's reset perturbation (the state right after the "
           'push: a cold start).'),
        'Snapshot strips: the recorded ground truth (CoM offset and trunk pitch) replayed into '
        "a ROS-free BipedPlant and rendered with PyBullet's TinyRenderer.",
        f'Wall-clock time of the whole demo: {time.monotonic() - started:.0f} s.']
    if any(e.t.size for e in episodes):
        md, html = write_report(out, episodes, images, preamble)
    else:
        md = html = None
    print('\n' + summary_table(episodes), file=stream)
    if md is not None:
        print(f'\nreport: {md.resolve()}\n        {html.resolve()}', file=stream, flush=True)
    return episodes


def main(argv=None) -> int:
    """Entry point of ``push_demo`` (``ros2 run hip_reflex push_demo``)."""
    args = build_parser().parse_args(argv)
    push = Push(*args.push) if args.push else None
    if args.gui and not os.environ.get('DISPLAY'):
        print('push_demo: --gui needs a display (DISPLAY is not set)', file=sys.stderr)
        return 2
    for name, value in (('duration', args.duration), ('wall-limit', args.wall_limit)):
        if not math.isfinite(value) or value <= 0.0:
            print(f'push_demo: --{name} must be > 0, got {value}', file=sys.stderr)
            return 2
    try:
        episodes = run_demo(args.scenarios, args.controllers, push, args.out, args.duration,
                            args.wall_limit, args.gui,
                            'inprocess' if args.inprocess else 'subprocess',
                            not args.no_snapshots, mode=args.mode,
                            protocol='reset' if args.reset_push else 'push')
    except ScenarioError as exc:
        print(f'push_demo: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return 0 if any(e.t.size for e in episodes) else 1


if __name__ == '__main__':
    sys.exit(main())
