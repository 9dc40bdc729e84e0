"""
reflex_node under sustained load: 1 kHz of sensor data for 60 s over DDS.

``reflex_node`` runs as its own process (the installed executable, or
``python -c`` on its entry point); this driver publishes ``/joint_states``
and ``/imu/data`` of a standing robot at 1 kHz (paced on ``perf_counter``,
stamps 1 ms apart, a little seeded noise on the pitch rate so the LQR has
work) and records, for every sample, the receive time of the reflex's
``/disturbance_classifier/state`` with that stamp (published in the same
callback right after the effort command).  Latency = that receive time minus
the sample's publish time.  Reported: the latency median and p99 in the first
and the last 10 s (a growing backlog would move them up), the fraction of
samples answered in each, the least-squares slope of latency over the run,
the command count, and the reflex process's CPU share and resident memory
(``/proc``, the whole process group) in the first and last 10 s.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_load.py [--seconds 60] [--json out.json]
"""

import argparse
import json
import math
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from bench_latency import _percentile, _reflex_argv, cpu_model
from bench_resources import _sample
import numpy as np

REPO = Path(__file__).resolve().parents[1]
JOINTS = ('left_hip', 'left_knee', 'right_hip', 'right_knee')


def _window(values, lo, hi):
    return [v for t, v in values if lo <= t < hi]


def run(seconds: float, window: float):
    """Run the driver; return the result dict."""
    import rclpy
    from hip_reflex.model.leg_kinematics import standing_pose
    from hip_reflex.model.robot_model import RobotModel
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray
    q_hip, q_knee = standing_pose(RobotModel())
    tmp = Path(tempfile.mkdtemp(prefix='bench_load_'))
    params = tmp / 'params.yaml'
    params.write_text("'/**':\n  ros__parameters:\n    sensor_timeout: 0.5\n")
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (env.get('PYTHONPATH', ''), str(REPO)) if p)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    log = open(tmp / 'reflex.log', 'wb')
    proc = subprocess.Popen(_reflex_argv(params), stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True, env=env)
    rclpy.init()
    node = rclpy.create_node('load_driver')
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    joint_pub = node.create_publisher(JointState, '/joint_states', reliable)
    imu_pub = node.create_publisher(Imu, '/imu/data', reliable)
    answered = {}  # stamp [ms] -> receive perf_counter [ns]
    commands = [0]

    def on_state(msg):
        # The stamp [s] is a float64 (~0.2 us resolution at today's epoch): key on ms.
        answered[int(round(msg.data[0] * 1e3))] = time.perf_counter_ns()

    def on_command(_msg):
        commands[0] += 1
    node.create_subscription(Float64MultiArray, '/disturbance_classifier/state', on_state,
                             reliable)
    node.create_subscription(Float64MultiArray, '/effort_controller/commands', on_command,
                             reliable)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    joint = JointState(name=list(JOINTS), position=[q_hip, q_knee, q_hip, q_knee],
                       velocity=[0.0] * 4, effort=[0.0] * 4)
    imu = Imu()
    imu.orientation.w = 1.0
    imu.linear_acceleration.z = 9.81
    rng = np.random.default_rng(8)
    published = []  # (stamp [ms], publish perf_counter [ns])
    resources = []  # (t [s], cpu seconds, rss MB)
    try:
        deadline = time.monotonic() + 30.0
        while not (node.count_subscribers('/joint_states') >= 1
                   and node.count_publishers('/disturbance_classifier/state') >= 1):
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f'reflex_node did not come up (log in {tmp})')
            executor.spin_once(timeout_sec=0.05)
        period_ns = 1_000_000
        n = int(seconds * 1000)
        stamp0 = node.get_clock().now().nanoseconds // 1_000_000 * 1_000_000  # whole ms
        start = time.perf_counter_ns()
        next_sample = 0
        for i in range(n):
            due = start + i * period_ns
            while True:
                now = time.perf_counter_ns()
                if now >= due:
                    break
                executor.spin_once(timeout_sec=max(0.0, (due - now) * 1e-9 - 1e-4))
            ns = stamp0 + i * period_ns
            joint.header.stamp.sec, joint.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            imu.header.stamp = joint.header.stamp
            imu.angular_velocity.y = float(rng.normal(0.0, 0.01))
            imu_pub.publish(imu)
            published.append((ns // 1_000_000, time.perf_counter_ns()))
            joint_pub.publish(joint)
            if i >= next_sample:
                cpu, rss = _sample(proc.pid)
                resources.append(((time.perf_counter_ns() - start) * 1e-9, cpu, rss))
                next_sample += 1000
        end = time.perf_counter_ns() + 500_000_000
        while time.perf_counter_ns() < end:
            executor.spin_once(timeout_sec=0.01)
        cpu, rss = _sample(proc.pid)
        resources.append(((time.perf_counter_ns() - start) * 1e-9, cpu, rss))
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(2.0)
        log.close()

    t0 = published[0][1]
    latency = [((t_pub - t0) * 1e-9, (answered[ns] - t_pub) * 1e-6)
               for ns, t_pub in published if ns in answered]
    times = np.array([t for t, _ in latency])
    values = np.array([v for _, v in latency])
    slope = float(np.polyfit(times, values, 1)[0]) if len(latency) > 10 else math.nan
    total = seconds

    def stats(lo, hi):
        lat = _window(latency, lo, hi)
        sent = sum(1 for _, t in published if lo <= (t - t0) * 1e-9 < hi)
        return {'median_ms': statistics.median(lat) if lat else math.nan,
                'p99_ms': _percentile(lat, 99), 'answered': len(lat) / max(sent, 1)}

    def usage(lo, hi):
        rows = [r for r in resources if lo <= r[0] <= hi]
        if len(rows) < 2:
            return math.nan, math.nan
        return (100.0 * (rows[-1][1] - rows[0][1]) / (rows[-1][0] - rows[0][0]),
                statistics.median(r[2] for r in rows))
    first, last = stats(0.0, window), stats(total - window, total)
    cpu_first, rss_first = usage(0.0, window)
    cpu_last, rss_last = usage(total - window, total + 1.0)
    return {
        'title': 'reflex_node fed at 1 kHz for a minute (backlog, latency drift, CPU, memory)',
        'command': 'python benchmarks/bench_load.py ' + ' '.join(sys.argv[1:]),
        'cpu': cpu_model(), 'cores': os.cpu_count(), 'seconds': seconds, 'samples': n,
        'answered': len(latency) / n, 'commands': commands[0],
        'latency_first_median_ms': first['median_ms'], 'latency_first_p99_ms': first['p99_ms'],
        'latency_last_median_ms': last['median_ms'], 'latency_last_p99_ms': last['p99_ms'],
        'answered_first': first['answered'], 'answered_last': last['answered'],
        'latency_slope_ms_per_s': slope,
        'cpu_first_pct': cpu_first, 'cpu_last_pct': cpu_last,
        'rss_first_mb': rss_first, 'rss_last_mb': rss_last,
        'load_average_1min': round(os.getloadavg()[0], 2),
        'notes': f'Windows: the first and the last {window:g} s. Latency = receive time of '
                 '/disturbance_classifier/state (same callback as the command) minus the '
                 'publish time of the sample with its stamp.',
    }


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--window', type=float, default=10.0)
    parser.add_argument('--json', type=Path, default=None)
    args = parser.parse_args(argv)
    result = run(args.seconds, args.window)
    for key, value in result.items():
        print(f'{key}: {value:.4g}' if isinstance(value, float) else f'{key}: {value}')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
