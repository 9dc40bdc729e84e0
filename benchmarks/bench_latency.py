"""
Reflex latency across processes, side by side with a bare rclpy echo (docs/benchmarks.md).

Four processes on this machine, one run:

- this *driver* publishes, like a ros2_control robot (``joint_state_broadcaster``
  then ``imu_sensor_broadcaster`` in one controller-manager cycle), for every
  sample ``/joint_states`` first and then ``/imu/data`` with the same stamp, at
  1 kHz (a standing robot); every ``--push-every``-th sample shows a push in
  BOTH messages: the trunk pitch rate jumps by ``--push-rate`` rad/s (IMU
  ``angular_velocity.y``) and the hips counter-rotate (joint velocities);
- ``reflex_node`` (the installed executable, or ``python -c`` on its entry
  point) answers every sample with an effort command; its sensor path pairs
  the joint sample with the IMU sample of the same stamp, so it can answer
  only once the IMU is in;
- a bare *echo* node gets exactly the same messages with the same QoS
  (``qos_profile_sensor_data``) and does nothing but pair them by stamp and
  republish ``[hip velocity, gyro y]`` (``benchmarks/bare_echo.py``, one node, on
  the same EventsExecutor as the reflex);
- a *listener* process records the receive time of both answer streams
  (``time.perf_counter_ns``: CLOCK_MONOTONIC, one clock for all processes),
  so the driver's publishing never delays a receive time; it spins rclpy's
  C++ ``EventsExecutor`` where available (a Python executor pass per message
  would load the 2 cores the measured nodes share).

Latency of a push = receive time of the answer to the push sample minus the
publish time of its ``/joint_states`` message (the first message that shows
it).  Pushes come in LEVELS sizes, so each answer names its push: the echo's
carries the pushed hip velocity, the reflex's the left-hip effort that the
pure code of the reflex (estimator, saturated LQR, virtual leg, with the
node's defaults) gives for that push (``expected_hip_effort``), within a
quarter of the spacing between sizes; so a reaction can neither be missed
nor faked by a threshold.  Samples without an answer (dropped by a
best-effort subscription or a late process) are counted as ``*_lost``, not
timed (also an answer later than ``WINDOW_NS``).  Medians and p99 over all
answered pushes, and the ratio reflex/echo at the median (target <= 1.3).

Usage::

    python benchmarks/bench_latency.py [--seconds 20] [--push-every 4] [--json out.json]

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
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from machine import cpu_model


REPO = Path(__file__).resolve().parents[1]
JOINTS = ('left_hip', 'left_knee', 'right_hip', 'right_knee')

LISTENER_SOURCE = r"""
import array, json, os, sys, time
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

rclpy.init()
node = rclpy.create_node('latency_listener')
reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
got = {k: (array.array('q'), array.array('d')) for k in ('reflex', 'echo')}


def record(key):
    times, values = got[key]
    def callback(msg):
        times.append(time.perf_counter_ns())
        values.append(msg.data[0])
    return callback


node.create_subscription(Float64MultiArray, '/effort_controller/commands', record('reflex'),
                         reliable)
node.create_subscription(Float64MultiArray, '/echo/commands', record('echo'), reliable)
try:  # C++ event loop: far less CPU per message than a Python executor pass
    from rclpy.experimental.events_executor import EventsExecutor
    executor = EventsExecutor()
except ImportError:
    executor = SingleThreadedExecutor()
executor.add_node(node)
stop = sys.argv[1] + '.stop'  # the driver creates it when the run is over
try:
    while not os.path.exists(stop):
        executor.spin_once(timeout_sec=0.05)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
with open(sys.argv[1], 'w') as out:
    json.dump({k: [list(t), list(v)] for k, (t, v) in got.items()}, out)
"""

#: Distinct push sizes (fractions of --push-rate added): each answer names its push.
LEVELS = 64
#: Longest latency that is timed [ns]; later answers count as lost.  Shorter than
#: LEVELS pushes, so an answer can never be taken for the next push of its size.
WINDOW_NS = 200_000_000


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


def push_rate_of(k: int, push_rate: float) -> float:
    """Return the pitch-rate jump [rad/s] of push ``k`` (one of LEVELS sizes)."""
    return push_rate * (1.0 + (k % LEVELS) / LEVELS)


def expected_hip_effort(rate: float) -> float:
    """
    Return the left-hip effort [N m] the reflex commands for a push sample.

    The pure path of ``reflex_node`` in ``--mode lqr`` (defaults): estimator on
    the driver's joint and IMU sample, saturated LQR, virtual-leg efforts.
    """
    from hip_reflex.control.efforts import command_efforts
    from hip_reflex.control.lqr import saturated_law
    from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
    from hip_reflex.model.leg_kinematics import standing_pose
    from hip_reflex.nodes.lqr_node import lqr_config_from, LQR_SPECS
    config = lqr_config_from({spec.name: spec.default for spec in LQR_SPECS})
    model = config.shared.model
    q_hip, q_knee = standing_pose(model)
    est = Estimator(model)
    est.update_joints(JointSample(1.0, model.joint_names, (q_hip, q_knee, q_hip, q_knee),
                                  (-rate, 0.0, -rate, 0.0)))
    est.update_imu(ImuSample(1.0, (0.0, 0.0, 0.0, 1.0), (0.0, rate, 0.0)))
    state = est.state
    tau = saturated_law(config.gain, state.x, state.x_dot, state.theta, state.theta_dot,
                        config.shared.lipfm.tau_max)
    return command_efforts(model, tau, state, config.shared.height_gains)[0]


def match_answers(pushes, times, values, expected, tolerance, window_ns=WINDOW_NS):
    """
    Return the latency [ms] of each push that got its answer.

    ``pushes``: (publish time [ns], push index); ``times``/``values``: the
    answer stream in receive order; ``expected(k)``: the answer value of push
    ``k``.  The answer of push ``k`` is the first value within ``tolerance`` of
    ``expected(k)`` received in ``[t_k, t_k + window_ns)`` (LEVELS distinct
    sizes: a push of the same size is LEVELS pushes away).
    """
    out, j = [], 0
    for t_push, k in pushes:
        while j < len(times) and times[j] < t_push:
            j += 1
        want = expected(k)
        m = j
        while m < len(times) and times[m] < t_push + window_ns:
            if abs(values[m] - want) <= tolerance:
                out.append((times[m] - t_push) * 1e-6)
                break
            m += 1
    return out


def _stop(procs):
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(2.0)


def run(seconds: float, push_every: int, push_rate: float, mode: str):
    """Run the driver; return the result dict."""
    import rclpy
    from hip_reflex.model.leg_kinematics import standing_pose
    from hip_reflex.model.robot_model import RobotModel
    from hip_reflex.nodes.shared import DEFAULT_IMU_FRAME
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    q_hip, q_knee = standing_pose(RobotModel())
    load_start = os.getloadavg()[0]
    levels = [expected_hip_effort(push_rate_of(k, push_rate)) for k in range(LEVELS)]
    standing = expected_hip_effort(0.0)
    answers = levels + [standing]
    spacing = min(abs(a - b) for i, a in enumerate(answers) for b in answers[i + 1:])  # [N m]
    tmp = Path(tempfile.mkdtemp(prefix='bench_latency_'))
    params = tmp / 'params.yaml'
    params.write_text(_params_yaml(mode))
    received_file = tmp / 'received.json'
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (env.get('PYTHONPATH', ''), str(REPO)) if p)
    names = ('reflex', 'echo', 'listener')
    echo = [sys.executable, str(Path(__file__).with_name('bare_echo.py')), '--executor', 'events']
    argvs = (_reflex_argv(params), echo,
             [sys.executable, '-c', LISTENER_SOURCE, str(received_file)])
    logs = [open(tmp / f'{name}.log', 'wb') for name in names]
    procs = [subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True, env=env)
             for argv, log in zip(argvs, logs)]
    rclpy.init()
    node = rclpy.create_node('latency_driver')
    # Like a ros2_control broadcaster: reliable publishers (the subscriptions are best effort).
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    joint_pub = node.create_publisher(JointState, '/joint_states', reliable)
    imu_pub = node.create_publisher(Imu, '/imu/data', reliable)
    joint = JointState(name=list(JOINTS), position=[q_hip, q_knee, q_hip, q_knee],
                       velocity=[0.0] * 4, effort=[0.0] * 4)
    imu = Imu()
    imu.header.frame_id = DEFAULT_IMU_FRAME  # the reflex drops IMU samples of other frames
    imu.orientation.w = 1.0
    imu.linear_acceleration.z = 9.81
    pushes = []  # (publish time of the push's /joint_states [ns], push index)
    n = int(seconds * 1000)
    try:
        deadline = time.monotonic() + 30.0
        while not (node.count_subscribers('/joint_states') >= 2
                   and node.count_subscribers('/imu/data') >= 2
                   and node.count_publishers('/effort_controller/commands') >= 1
                   and node.count_subscribers('/effort_controller/commands') >= 1
                   and node.count_publishers('/echo/commands') >= 1
                   and node.count_subscribers('/echo/commands') >= 1):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                raise RuntimeError(f'reflex_node / echo / listener did not come up '
                                   f'(logs in {tmp})')
            time.sleep(0.05)
        time.sleep(1.0)  # let the matching settle both ways
        period_ns = 1_000_000
        start = time.perf_counter_ns()
        stamp0 = node.get_clock().now().nanoseconds
        warmup = 500
        gap = push_every if mode == 'lqr' else max(push_every, 500)
        if LEVELS * gap * period_ns <= WINDOW_NS:
            raise ValueError(f'--push-every {push_every}: pushes of one size must be more '
                             f'than {WINDOW_NS * 1e-6:.0f} ms apart')
        for i in range(n):
            due = start + i * period_ns
            wait = due - time.perf_counter_ns()
            if wait > 0:
                time.sleep(wait * 1e-9)
            is_push = i >= warmup and (i - warmup) % gap == 0
            k = len(pushes)
            rate = push_rate_of(k, push_rate) if is_push else 0.0
            ns = stamp0 + i * period_ns
            joint.header.stamp.sec, joint.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            imu.header.stamp = joint.header.stamp
            joint.velocity = [-rate, 0.0, -rate, 0.0]
            imu.angular_velocity.y = rate
            t_pub = time.perf_counter_ns()
            joint_pub.publish(joint)
            imu_pub.publish(imu)
            if is_push:
                pushes.append((t_pub, k))
        time.sleep(0.5)  # the last answers
        Path(str(received_file) + '.stop').touch()
        try:
            procs[2].wait(20.0)  # the listener writes its record and exits
        except subprocess.TimeoutExpired:
            pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        _stop(procs)
        for log in logs:
            log.close()
    try:
        received = json.loads(received_file.read_text())
    except (OSError, ValueError) as exc:
        raise RuntimeError(f'the listener wrote no record (logs in {tmp}): {exc}') from exc
    reflex = match_answers(pushes, *received['reflex'], lambda k: levels[k % LEVELS],
                           spacing / 4.0)
    echo = match_answers(pushes, *received['echo'],
                         lambda k: -push_rate_of(k, push_rate), 1e-12)
    result = {
        'title': 'Reflex latency across processes vs a bare rclpy echo',
        'command': 'python benchmarks/bench_latency.py ' + ' '.join(sys.argv[1:]),
        'cpu': cpu_model(), 'cores': os.cpu_count(), 'mode': mode,
        'rate_hz': 1000, 'samples': n, 'pushes': len(pushes),
        'reflex_answers': len(received['reflex'][0]), 'echo_answers': len(received['echo'][0]),
        'reflex_reacted': len(reflex), 'echo_reacted': len(echo),
        'reflex_lost': len(pushes) - len(reflex), 'echo_lost': len(pushes) - len(echo),
        'reflex_median_ms': statistics.median(reflex) if reflex else math.nan,
        'reflex_p99_ms': _percentile(reflex, 99),
        'echo_median_ms': statistics.median(echo) if echo else math.nan,
        'echo_p99_ms': _percentile(echo, 99),
        'load_average_1min_start': load_start, 'load_average_1min': os.getloadavg()[0],
    }
    result['ratio_median'] = result['reflex_median_ms'] / result['echo_median_ms'] \
        if echo and reflex else math.nan
    result['ratio_p99'] = result['reflex_p99_ms'] / result['echo_p99_ms'] \
        if echo and reflex else math.nan
    result['target_ratio'] = 1.3
    return result


def main(argv=None) -> int:
    """Parse the arguments, run, print (and write JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='length of the run [s]')
    parser.add_argument('--push-every', type=int, default=4, help='samples between pushes')
    parser.add_argument('--push-rate', type=float, default=0.1,
                        help='pitch-rate jump of a push sample [rad/s]')
    parser.add_argument('--mode', choices=('lqr', 'primitive'), default='lqr')
    parser.add_argument('--json', type=Path, help='write the result here')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if args.seconds <= 0 or args.push_every < 2:
        parser.error('--seconds must be > 0 and --push-every >= 2')
    result = run(args.seconds, args.push_every, args.push_rate, args.mode)
    for key, value in result.items():
        print(f'{key}: {value:.4g}' if isinstance(value, float) else f'{key}: {value}')
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
