"""
Real-time factor of the simulated biped: the plant alone, and through sim_bridge.

Two measurements in the same run, on the same machine:

1. *plant*: ``BipedPlant.step`` in a loop, no ROS (the issue's target is
   >= 20x real time at a 1 ms step);
2. *bridge*: the ``sim_bridge`` node in ``lockstep`` mode in one process and a
   trivial controller node in another (it answers every /joint_states with a
   constant effort command, the standing efforts). Each physics step then costs
   one simulation step plus a DDS round trip through two Python processes.

Every run starts from a reset; the figures are medians over the runs, and
medians and p99 of the per-step wall time. Usage::

    python benchmarks/bench_bridge.py [--runs 11] [--ticks 1000] [--periods 1 5]
                                      [--json out.json]

ROS_DOMAIN_ID is taken from the environment (ROS_AUTOMATIC_DISCOVERY_RANGE is
set to LOCALHOST if unset).
"""

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import time

from machine import cpu_model


REPO = Path(__file__).resolve().parents[1]


def percentile(values, q):
    """Return the q-th percentile of values, q in [0, 100], by linear interpolation."""
    import numpy as np
    return float(np.percentile(np.asarray(values, dtype=float), q))


# --------------------------------------------------------------- plant alone
def bench_plant(runs, ticks):
    """Step the ROS-free plant ``ticks`` times per run; return runs, step times, time step."""
    from sim_bridge.plant import BipedPlant
    plant = BipedPlant()
    results, step_times = [], []
    try:
        hold = plant.standing_efforts
        for run in range(runs):
            plant.reset()
            times = []
            start = time.perf_counter()
            for _ in range(ticks):
                t0 = time.perf_counter()
                plant.step(hold)
                times.append(time.perf_counter() - t0)
            wall = time.perf_counter() - start
            step_times.extend(times)
            results.append({'run': run, 'rtf': ticks * plant.time_step / wall,
                            'fallen': bool(plant.observe().truth.fallen)})
        time_step = plant.time_step
    finally:
        plant.close()
    return results, step_times, time_step


# ------------------------------------------------------- controller process
def controller_main(runs, ticks, timeout):
    """Run the trivial lockstep controller; print one JSON line with the timings."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    rclpy.init()
    node = Node('bench_trivial_controller')
    state = {'answered': -1, 'log': None, 'hold': None}
    pub = node.create_publisher(Float64MultiArray, '/effort_controller/commands', 10)

    def on_state(msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if state['log'] is None or stamp <= state['answered']:
            return
        state['answered'] = stamp
        if state['hold'] is None:
            state['hold'] = [float(v) for v in msg.effort]  # standing efforts after reset
        state['log'].append((time.perf_counter(), stamp))
        pub.publish(Float64MultiArray(data=state['hold']))

    node.create_subscription(JointState, '/joint_states', on_state, qos_profile_sensor_data)
    reset = node.create_client(Trigger, '/sim_bridge/reset')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    out = {'runs': [], 'tick_ms': []}
    try:
        deadline = time.monotonic() + timeout
        while not reset.service_is_ready() or pub.get_subscription_count() < 1:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError('sim_bridge did not come up')
        for run in range(runs):
            state['log'] = None
            future = reset.call_async(Trigger.Request())
            while not future.done():
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline:
                    raise RuntimeError('reset did not answer')
            state['log'] = []
            state['answered'] = -1
            state['hold'] = None
            # The reset state may have gone by before the log was armed: kick once.
            time.sleep(0.05)
            executor.spin_once(timeout_sec=0.0)
            if not state['log']:
                pub.publish(Float64MultiArray(data=[0.0] * 4))
            while len(state['log']) < ticks + 1:
                executor.spin_once(timeout_sec=0.1)
                if time.monotonic() > deadline:
                    raise RuntimeError(f'run {run}: only {len(state["log"])} states')
            log = state['log'][1:ticks + 1]  # from the first answered state on
            walls = [w for w, _ in log]
            stamps = [s for _, s in log]
            wall = walls[-1] - walls[0]
            sim = (stamps[-1] - stamps[0]) * 1e-9
            out['runs'].append({'run': run, 'rtf': sim / wall, 'steps': len(log) - 1})
            out['tick_ms'].extend(1e3 * (b - a) for a, b in zip(walls, walls[1:]))
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(out), flush=True)


# ------------------------------------------------------------------- bridge
def bench_bridge(runs, ticks, timeout, period=1):
    """
    Start the bridge and the controller as two processes; return their timings.

    ``period`` is the bridge's ``control_period_steps``; the controller answers
    ``ticks // period`` states per run, so every run covers the same simulated time.
    """
    import sim_bridge
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    root = str(Path(sim_bridge.__file__).resolve().parents[1])  # the one measured here
    env['PYTHONPATH'] = os.pathsep.join([root] + (
        [env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    bridge = subprocess.Popen(
        [sys.executable, '-m', 'sim_bridge.node', '--ros-args', '-p', 'mode:=lockstep',
         '-p', 'lockstep_timeout:=1.0', '-p', f'control_period_steps:={period}',
         '--log-level', 'warn'],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        controller = subprocess.run(
            [sys.executable, __file__, '--controller', '--runs', str(runs),
             '--ticks', str(max(10, ticks // period)), '--timeout', str(timeout)],
            env=env, capture_output=True, text=True, timeout=timeout + 30)
    finally:
        bridge.send_signal(signal.SIGINT)
        try:
            bridge.wait(timeout=10)
        except subprocess.TimeoutExpired:
            bridge.kill()
            bridge.wait()
    if controller.returncode != 0:
        raise RuntimeError(f'controller failed:\n{controller.stderr[-3000:]}\n'
                           f'bridge:\n{bridge.stderr.read()[-3000:]}')
    return json.loads(controller.stdout.strip().splitlines()[-1])


def main(argv=None):
    """Run both measurements, print them, and optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=11)
    # 1 s per run: with only the standing efforts held the robot is still upright
    # (it falls later, and a fallen robot is not what is worth timing).
    parser.add_argument('--ticks', type=int, default=1000, help='physics steps per run')
    parser.add_argument('--timeout', type=float, default=600.0, help='[s] overall bound')
    parser.add_argument('--periods', type=int, nargs='+', default=[1, 5],
                        help='control_period_steps values to measure the bridge with')
    parser.add_argument('--json', type=Path, help='write the results here')
    parser.add_argument('--controller', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.runs < 1 or args.ticks < 10 or min(args.periods) < 1:
        parser.error('need --runs >= 1, --ticks >= 10 and --periods >= 1')
    if args.controller:
        controller_main(args.runs, args.ticks, args.timeout)
        return 0
    try:
        import sim_bridge  # noqa: F401 - installed (make bench) or on PYTHONPATH
    except ImportError:
        sys.path.insert(0, str(REPO))
    load_start = os.getloadavg()[0]
    plant_runs, step_times, time_step = bench_plant(args.runs, args.ticks)
    plant_rtf = statistics.median(r['rtf'] for r in plant_runs)
    result = {
        'title': 'Simulation real-time factor: plant alone vs through sim_bridge (lockstep)',
        'command': (f'python benchmarks/bench_bridge.py --runs {args.runs} '
                    f'--ticks {args.ticks} --periods {" ".join(map(str, args.periods))}'),
        'cpu': cpu_model(),
        'cores': os.cpu_count(),
        'runs': args.runs,
        'physics_steps_per_run': args.ticks,
        'plant_rtf_median': plant_rtf,
        'plant_step_us_median': 1e6 * statistics.median(step_times),
        'plant_step_us_p99': 1e6 * percentile(step_times, 99),
        # time step / median step time: what an uncontended core would give; on a
        # shared machine the run-time ratio above is dragged down by preemptions.
        'plant_rtf_from_median_step': time_step / statistics.median(step_times),
    }
    print(f'CPU: {result["cpu"]} ({result["cores"]} cores)')
    print(f'plant alone: real-time factor {plant_rtf:6.1f}x (median of {args.runs} runs), '
          f'step {result["plant_step_us_median"]:.0f} us median, '
          f'{result["plant_step_us_p99"]:.0f} us p99 '
          f'(1 ms / median step = {result["plant_rtf_from_median_step"]:.1f}x)')
    bridge_rows = []
    for period in args.periods:
        bridge = bench_bridge(args.runs, args.ticks, args.timeout, period)
        rtf = statistics.median(r['rtf'] for r in bridge['runs'])
        row = {'control_period_steps': period,
               'bridge_rtf_median': rtf,
               'bridge_rtf_min': min(r['rtf'] for r in bridge['runs']),
               'exchange_ms_median': statistics.median(bridge['tick_ms']),
               'exchange_ms_p99': percentile(bridge['tick_ms'], 99),
               'rtf_from_median_exchange':
                   period * time_step * 1e3 / statistics.median(bridge['tick_ms'])}
        bridge_rows.append(row)
        result[f'bridge_rtf_median_period_{period}'] = rtf
        print(f'bridge lockstep, {period:3d} step(s) per command: real-time factor '
              f'{rtf:6.2f}x (median of {args.runs} runs), one exchange '
              f'{row["exchange_ms_median"]:.3f} ms median, {row["exchange_ms_p99"]:.3f} ms p99 '
              f'(period / median exchange = {row["rtf_from_median_exchange"]:.2f}x)')
    result['bridge'] = bridge_rows
    result['load_average_1min'] = f'{load_start:.1f} at start, {os.getloadavg()[0]:.1f} at end'
    print(f'load average (1 min): {result["load_average_1min"]}')
    result['plant_runs'] = [{'run': p['run'], 'plant_rtf': p['rtf'], 'fallen': p['fallen']}
                            for p in plant_runs]
    result['notes'] = (
        'Physics step 1 ms, SEA actuators, standing efforts held, every run from a reset. '
        'Bridge: sim_bridge (lockstep) and a trivial controller node in two processes '
        '(Fast DDS); each command costs one DDS round trip plus the bridge publishing four '
        'state messages, so at 1 step per command the real-time factor is bounded by '
        '1 ms / round trip. control_period_steps > 1 exchanges a command every N steps. '
        'The machine is shared: compare numbers from the same run only; the '
        '"from median" factors discount preemption by other processes. '
        'Target without ROS: >= 20x.')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
