"""
Reflex latency across processes, side by side with a bare rclpy echo (DESIGN.md 6).

Three processes on this machine, one run:

- this *driver* publishes ``/joint_states`` and ``/imu/data`` at 1 kHz (a
  standing robot); every ``--push-every``-th sample shows a push: the trunk
  pitch rate jumps by ``--push-rate`` rad/s (IMU ``angular_velocity.y``) and
  the hips counter-rotate (joint velocities), for that one sample;
- ``reflex_node`` (the installed executable, or ``python -c`` on its entry
  point) answers every sample with an effort command;
- a bare *echo* node (JointState in, Float64MultiArray out with the joint
  velocities, SingleThreadedExecutor, nothing else) answers every sample.

Latency of a push = receive time of the first command that reacts to it minus
the publish time of the push sample.  The echo reacts by copying the marked
velocities; the reflex reacts by changing the hip effort (LQR on the jumped
pitch rate, or the primitive once the detector fires) by more than
``--threshold`` N m from the median standing command.  Medians and p99 over
all pushes, and the ratio reflex/echo at the median (target <= 1.3).

Usage::

    python benchmarks/bench_latency.py [--seconds 20] [--push-every 10] [--json out.json]

``--mode lqr`` (default) runs the reflex with ``enabled: false`` and the
detector off (triggers out of reach), so every push sample is answered by the
full sensor path (estimator, classifier, LQR) and pushes can be dense;
``--mode primitive`` keeps the detector and primitives on (pushes every
0.5 s at least, so the detector re-arms; fewer samples).
"""

import argparse
import json
import math
import os
from pathlib import Path
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
JOINTS = ('left_hip', 'left_knee', 'right_hip', 'right_knee')

ECHO_SOURCE = r"""
import sys
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

rclpy.init()
node = rclpy.create_node('bare_echo')
pub = node.create_publisher(Float64MultiArray, '/echo/commands',
                            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
node.create_subscription(JointState, '/joint_states',
                         lambda m: pub.publish(Float64MultiArray(data=list(m.velocity))),
                         qos_profile_sensor_data)
executor = SingleThreadedExecutor()
executor.add_node(node)
try:
    executor.spin()
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def cpu_model():
    """Return the CPU model name from /proc/cpuinfo (or the platform string)."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _reflex_argv(params_file: Path):
    try:
        from ament_index_python.packages import get_package_prefix
        exe = Path(get_package_prefix('hip_reflex')) / 'lib' / 'hip_reflex' / 'reflex_node'
        if os.access(exe, os.X_OK):
            return [str(exe), '--ros-args', '--params-file', str(params_file)]
    except (ImportError, LookupError, OSError, ValueError):
        pass
    return [sys.executable, '-c', 'import sys; from hip_reflex.nodes.reflex_node import main; '
            'sys.exit(main())', '--ros-args', '--params-file', str(params_file)]


def _params_yaml(mode: str) -> str:
    values = {'sensor_timeout': 0.5}
    if mode == 'lqr':
        values['enabled'] = 'false'
        for key in ('detection.s_trigger', 'detection.theta_trigger',
                    'detection.theta_dot_trigger', 'detection.s_jump',
                    'detection.theta_dot_jump'):
            values[key] = 99.0
    else:
        values['detection.clear_hold'] = 0.05
    out = []
    for section in ("'/**'", 'reflex_node', 'disturbance_classifier', 'primitive_generator',
                    'lqr_fallback'):
        out += [f'{section}:', '  ros__parameters:']
        out += [f'    {k}: {v}' for k, v in values.items()]
    return '\n'.join(out) + '\n'


def _percentile(values, q):
    ordered = sorted(values)
    if not ordered:
        return math.nan
    k = min(len(ordered) - 1, max(0, int(math.ceil(q / 100.0 * len(ordered))) - 1))
    return ordered[k]


def run(seconds: float, push_every: int, push_rate: float, threshold: float, mode: str):
    """Run the driver; return the result dict."""
    import rclpy
    from hip_reflex.leg_kinematics import standing_pose
    from hip_reflex.robot_model import RobotModel
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray
    q_hip, q_knee = standing_pose(RobotModel())
    tmp = Path(tempfile.mkdtemp(prefix='bench_latency_'))
    params = tmp / 'params.yaml'
    params.write_text(_params_yaml(mode))
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (env.get('PYTHONPATH', ''), str(REPO)) if p)
    procs = []
    logs = [open(tmp / 'reflex.log', 'wb'), open(tmp / 'echo.log', 'wb')]
    procs.append(subprocess.Popen(_reflex_argv(params), stdout=logs[0],
                                  stderr=subprocess.STDOUT, start_new_session=True, env=env))
    procs.append(subprocess.Popen([sys.executable, '-c', ECHO_SOURCE], stdout=logs[1],
                                  stderr=subprocess.STDOUT, start_new_session=True, env=env))
    rclpy.init()
    node = rclpy.create_node('latency_driver')
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    joint_pub = node.create_publisher(JointState, '/joint_states', reliable)
    imu_pub = node.create_publisher(Imu, '/imu/data', reliable)
    received = {'reflex': [], 'echo': []}  # (t_ns, hip effort or marker)
    node.create_subscription(
        Float64MultiArray, '/effort_controller/commands',
        lambda m: received['reflex'].append((time.perf_counter_ns(), m.data[0])), reliable)
    node.create_subscription(
        Float64MultiArray, '/echo/commands',
        lambda m: received['echo'].append((time.perf_counter_ns(), m.data[0])), reliable)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    joint = JointState(name=list(JOINTS), position=[q_hip, q_knee, q_hip, q_knee],
                       velocity=[0.0] * 4, effort=[0.0] * 4)
    imu = Imu()
    imu.orientation.w = 1.0
    imu.linear_acceleration.z = 9.81
    pushes = []  # publish time [ns] of each push sample
    try:
        deadline = time.monotonic() + 30.0
        while not (node.count_subscribers('/joint_states') >= 2
                   and node.count_publishers('/effort_controller/commands') >= 1
                   and node.count_publishers('/echo/commands') >= 1):
            if time.monotonic() > deadline:
                raise RuntimeError(f'reflex_node / echo did not come up (logs in {tmp})')
            executor.spin_once(timeout_sec=0.05)
        period_ns = 1_000_000
        start = time.perf_counter_ns()
        stamp0 = node.get_clock().now().nanoseconds
        n = int(seconds * 1000)
        warmup = 500
        gap = push_every if mode == 'lqr' else max(push_every, 500)
        for i in range(n):
            due = start + i * period_ns
            while True:
                now = time.perf_counter_ns()
                if now >= due:
                    break
                executor.spin_once(timeout_sec=max(0.0, (due - now) * 1e-9 - 1e-4))
            is_push = i >= warmup and (i - warmup) % gap == 0
            rate = push_rate if is_push else 0.0
            ns = stamp0 + i * period_ns
            joint.header.stamp.sec, joint.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            imu.header.stamp = joint.header.stamp
            joint.velocity = [-rate, 0.0, -rate, 0.0]
            imu.angular_velocity.y = rate
            imu_pub.publish(imu)
            t_pub = time.perf_counter_ns()
            joint_pub.publish(joint)
            if is_push:
                pushes.append(t_pub)
        end = time.perf_counter_ns() + 200_000_000
        while time.perf_counter_ns() < end:
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs:
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(2.0)
        for log in logs:
            log.close()

    def latencies(stream, reacted):
        out, j = [], 0
        for k, t_push in enumerate(pushes):
            limit = pushes[k + 1] if k + 1 < len(pushes) else math.inf
            while j < len(stream) and stream[j][0] < t_push:
                j += 1
            m = j
            while m < len(stream) and stream[m][0] < limit:
                if reacted(stream[m][1]):
                    out.append((stream[m][0] - t_push) * 1e-6)
                    break
                m += 1
        return out

    baseline = statistics.median(v for _, v in received['reflex']) if received['reflex'] \
        else 0.0
    reflex = latencies(received['reflex'], lambda v: abs(v - baseline) > threshold)
    echo = latencies(received['echo'], lambda v: abs(v + push_rate) < 1e-9)
    result = {
        'title': 'Reflex latency across processes vs a bare rclpy echo',
        'command': 'python benchmarks/bench_latency.py ' + ' '.join(sys.argv[1:]),
        'cpu': cpu_model(), 'cores': os.cpu_count(), 'mode': mode,
        'rate_hz': 1000, 'samples': n, 'pushes': len(pushes),
        'reflex_reacted': len(reflex), 'echo_reacted': len(echo),
        'reflex_median_ms': statistics.median(reflex) if reflex else math.nan,
        'reflex_p99_ms': _percentile(reflex, 99),
        'echo_median_ms': statistics.median(echo) if echo else math.nan,
        'echo_p99_ms': _percentile(echo, 99),
        'load_average_1min': os.getloadavg()[0],
    }
    result['ratio_median'] = result['reflex_median_ms'] / result['echo_median_ms'] \
        if echo and reflex else math.nan
    result['target_ratio'] = 1.3
    return result


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='length of the run [s]')
    parser.add_argument('--push-every', type=int, default=10, help='samples between pushes')
    parser.add_argument('--push-rate', type=float, default=0.1,
                        help='pitch-rate jump of a push sample [rad/s]')
    parser.add_argument('--threshold', type=float, default=0.05,
                        help='hip effort change that counts as the reflex reacting [N m]')
    parser.add_argument('--mode', choices=('lqr', 'primitive'), default='lqr')
    parser.add_argument('--json', type=Path, help='write the result here')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if args.seconds <= 0 or args.push_every < 2:
        parser.error('--seconds must be > 0 and --push-every >= 2')
    result = run(args.seconds, args.push_every, args.push_rate, args.threshold, args.mode)
    for key, value in result.items():
        print(f'{key}: {value:.4g}' if isinstance(value, float) else f'{key}: {value}')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
