"""
A push trial the way a user runs one: installed executables, standing, then pushed.

:func:`run_trial` starts ``sim_bridge`` and ``reflex_node`` from the colcon
install exactly as ``ros2 launch hip_reflex sim_push_recovery.launch.py``
does (each its own process, with ``config/sim.yaml`` and
``config/reflex.yaml`` of the installed share directory, the reflex on the
simulator's ``/clock``), in ``realtime`` (the default, paced by the wall
clock) or ``lockstep`` mode.  An observer in this process subscribes to the
ground truth, the foot position, the effort commands, the push report and
``/diagnostics``.  Once the reflex has held the robot for ``stand`` seconds
of simulated time, the observer pushes it while it runs: an impulse on
``/sim_bridge/impulse`` or a wrench on ``/push``.  It records ``after``
seconds, ends both processes with SIGINT (by their process ids), and reads
their exit codes and logs: the reflex's final command and a clean exit are
part of the result.

Recovery is judged on the simulator's ground truth with
:func:`hip_reflex.eval.evaluation.recovery_time` (the one recovery criterion):
``|S| < 0.01 m/s``, ``|theta| < 0.01 rad``, ``|theta_dot| < 0.05 rad/s``
from then on, ``S = omega x + x_dot`` with ``x`` the CoM relative to the
foot and ``omega`` of the reflex's LIPFM model.

Everything is bounded in wall-clock time.  ROS traffic stays on this machine
when the caller's environment says so (``ROS_AUTOMATIC_DISCOVERY_RANGE``,
``ROS_DOMAIN_ID``: the Makefile sets both).
"""

import math
import re
import subprocess
import tempfile
import time
from typing import Dict, List, Optional, Sequence

from hip_reflex.control.control_defaults import IDENTIFIED
from hip_reflex.eval.installed import config_file, executable, installed_prefix
from hip_reflex.eval.launch_args import launch_commands
from hip_reflex.eval.processes import cpu_seconds, stop_process
from hip_reflex.eval.trial_observer import TrialObserver
from hip_reflex.eval.trial_types import (evaluate_trial, FALL_COM_HEIGHT, FALL_PITCH, PAPER_PUSHES,
                                         Push, summarize, TrialResult)

# The names of the trial's types, launch lines and processes stay importable from here.
__all__ = ['FALL_COM_HEIGHT', 'FALL_PITCH', 'PAPER_PUSHES', 'Push', 'TrialResult',
           'config_file', 'cpu_seconds', 'executable', 'installed_prefix', 'launch_commands',
           'run_session', 'run_trial', 'summarize']


def run_trial(push: Push, **options) -> TrialResult:
    """
    Run one push in a fresh launch (:func:`run_session` with one push).

    Keyword arguments are those of :func:`run_session`.
    """
    return run_session([push], **options)[0]


def run_session(pushes: Sequence[Push], mode: str = 'realtime',
                controller: str = 'closed_loop', stand: float = 3.0, after: float = 4.0,
                wall_limit: Optional[float] = None,
                reflex_params: Optional[Dict[str, object]] = None,
                sim_params: Optional[Dict[str, object]] = None,
                omega: float = IDENTIFIED.omega, hold: float = 0.5,
                on_ground: float = 0.0) -> List[TrialResult]:
    """
    Push a running robot several times in one launch; return a result per push.

    Before each push the robot stands for ``stand`` seconds (after the last
    push's record, or after the reset that follows a fall: the observer then
    calls ``/sim_bridge/reset`` as a user would).  Each result carries the
    ground truth of its own push; the processes' exit codes, tracebacks, logs,
    diagnostics and the reflex's final command are those of the whole launch
    (the same objects in every result).

    Parameters
    ----------
    pushes : sequence of Push
        The pushes, in order; at least one.
    mode : str
        ``'realtime'`` or ``'lockstep'`` (the simulator's ``mode``).
    controller : str
        ``primitive_generator.controller`` of the reflex (``'closed_loop'``,
        ``'lqr'``, ...).
    stand : float
        Simulated time [s] the reflex holds the robot before each push, >= 0.
    after : float
        Simulated time [s] recorded after each push, > ``hold``.
    wall_limit : float, optional
        Wall-clock bound [s] of the whole session (default: 30 s plus 4 times
        the simulated time).
    reflex_params, sim_params : dict, optional
        Extra ``-p name:=value`` for ``reflex_node`` (node-qualified names such
        as ``primitive_generator:enabled`` work as ``--ros-args -p``) and for
        ``sim_bridge``.
    omega : float
        ``omega`` [1/s] of ``S = omega x + x_dot`` in the recovery test.
    hold : float
        The recovery test must hold for this long at the end [s].
    on_ground : float
        After a fall, the robot lies on the ground (the reflex running) for
        this long [s of sim time] before the reset.

    Raises
    ------
    ValueError
        If an argument is out of range.
    RuntimeError
        If a process exits early or the reflex never commands.

    """
    pushes = list(pushes)
    if not pushes or not all(isinstance(p, Push) for p in pushes):
        raise ValueError(f'pushes must be a non-empty sequence of Push, got {pushes!r}')
    if mode not in ('realtime', 'lockstep'):
        raise ValueError(f"mode must be 'realtime' or 'lockstep', got {mode!r}")
    if wall_limit is None:
        wall_limit = 30.0 + 4.0 * len(pushes) * (stand + after + on_ground)
    if not (stand >= 0.0 and after > hold > 0.0 and wall_limit > 0.0):
        raise ValueError(f'need stand >= 0, after > hold > 0, wall_limit > 0; got stand '
                         f'{stand!r}, after {after!r}, hold {hold!r}, wall {wall_limit!r}')
    results = [TrialResult(push=p, mode=mode, controller=controller) for p in pushes]
    shared = results[0]
    started = time.monotonic()
    deadline = started + wall_limit
    commands = launch_commands(mode, controller, dict(reflex_params or {}),
                               dict(sim_params or {}))
    logs = {name: tempfile.TemporaryFile(mode='w+') for name in commands}
    procs = {}
    windows = []  # (sent at [s sim], end of record [s sim]) per push
    cpu_shares = []  # per push: {process: CPU share [% of a core] from push to record end}
    observer = TrialObserver()
    try:
        for name, argv in commands.items():
            procs[name] = subprocess.Popen(argv, stdout=logs[name], stderr=subprocess.STDOUT,
                                           text=True)

        def alive():
            return all(p.poll() is None for p in procs.values())

        def sim_now():
            return observer.truth[-1][0] if observer.truth else -math.inf

        def left():
            return max(1.0, deadline - time.monotonic())

        # Running: commands flow, and the foot and the ground truth are heard (each
        # subscription is matched on its own: one can be heard well after another).
        if not observer.spin_until(lambda: not alive() or (
                len(observer.commands) > 50 and math.isfinite(observer.last_foot_x)
                and observer.truth and math.isfinite(observer.truth[-1][1])),
                left()) or not alive():
            raise RuntimeError('the reflex never commanded the simulator, or its ground truth '
                               'and foot were never heard' + _log_tail(logs))
        for push in pushes:
            stand_until = sim_now() + stand
            observer.spin_until(lambda: not alive() or sim_now() >= stand_until, left())
            if not alive():
                raise RuntimeError('a process ended while standing' + _log_tail(logs))
            cpu_before = {n: cpu_seconds(p.pid) for n, p in procs.items()}
            wall_before = time.monotonic()
            observer.send(push)
            sent_at = sim_now()
            observer.spin_until(lambda: not alive() or sim_now() >= sent_at + after
                                or (observer.truth and abs(observer.truth[-1][3]) > FALL_PITCH
                                    and sim_now() >= sent_at + 0.5), left())
            windows.append((sent_at, sim_now()))
            wall = max(time.monotonic() - wall_before, 1e-9)
            cpu_shares.append({n: 100.0 * (cpu_seconds(p.pid) - cpu_before[n]) / wall
                               for n, p in procs.items()})
            last = observer.truth[-1]
            if abs(last[3]) > FALL_PITCH or last[5] < FALL_COM_HEIGHT:
                lying_until = sim_now() + on_ground
                observer.spin_until(lambda: not alive() or sim_now() >= lying_until, left())
                observer.reset_simulator(left())
                reset_at = sim_now()
                observer.spin_until(lambda: sim_now() > reset_at + 0.05, left())
        before_stop = len(observer.commands)
        # The user's Ctrl-C: the reflex first, so that its final command is seen.
        shared.exit_codes['reflex_node'] = stop_process(procs['reflex_node'])
        observer.spin_for(0.3)
        if len(observer.commands) > before_stop:
            shared.final_command = observer.commands[-1][1]
        shared.exit_codes['sim_bridge'] = stop_process(procs['sim_bridge'])
    finally:
        for name, proc in procs.items():
            if name not in shared.exit_codes:
                shared.exit_codes[name] = stop_process(proc)
        for name, log in logs.items():
            log.seek(0)
            shared.logs[name] = log.read()
            log.close()
            shared.tracebacks[name] = shared.logs[name].count('Traceback')
        shared.wall_time = time.monotonic() - started
        observer.close()
    stamps = _push_stamps(shared.logs.get('sim_bridge', ''))
    truth = [r for r in observer.truth if math.isfinite(r[1])]
    for k, result in enumerate(results):
        result.exit_codes, result.tracebacks, result.logs = \
            shared.exit_codes, shared.tracebacks, shared.logs
        result.final_command, result.wall_time = shared.final_command, shared.wall_time
        result.diagnostics = observer.diagnostics
        result.max_speed, result.max_height = observer.max_speed, observer.max_height
        result.commands = observer.commands
        if k < len(cpu_shares):
            result.cpu_percent = cpu_shares[k]
        if k < len(windows) and k < len(stamps):
            result.push_stamp = stamps[k]
            end = windows[k][1]
            result.truth = [r for r in truth if result.push_stamp - 0.5 <= r[0] <= end]
        evaluate_trial(result, omega, hold)
    return results


def _push_stamps(log: str) -> List[float]:
    """Return the sim times the simulator logged for pushes ('... at t = 3.456 s'), in order."""
    return [float(t) for t in re.findall(r'\]: (?:impulse|push): .* at t = ([0-9.]+) s', log)]


def _log_tail(logs) -> str:
    text = []
    for name, log in logs.items():
        log.flush()
        log.seek(0)
        text.append(f'\n--- {name}:\n' + '\n'.join(log.read().splitlines()[-15:]))
    return ''.join(text)
