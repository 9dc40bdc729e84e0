"""
Garbage interleaved into a live sim_bridge stream while reflex_node holds the robot.

``sim_bridge`` runs as a subprocess in lockstep (it steps once the command
of its last state arrived, or after ``lockstep_timeout``); ``reflex_node``
and an injector run in this process.  The injector answers a seeded random
fifth of the bridge's ``/joint_states`` with one malformed ``/joint_states``
or ``/imu/data`` of a known defect (NaN or inf, wrong lengths, a missing or
duplicated joint, a zero or non-normalised quaternion, an old or a far-future
stamp, a huge value) on the same topics, and gives the robot a small push through
``/sim_bridge/impulse`` midway.  Asserted: the robot stays up and ends at
rest (ground truth), every effort command that goes out is finite and within
the joint limits, the reflex keeps commanding, every defect that reached the
estimator is rejected under its reason (no other reason counts), and those
counts are what ``/diagnostics`` shows.  ROS_DOMAIN_ID comes from the
environment; everything is bounded in wall-clock time.
"""

import math
import subprocess
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from hip_reflex.nodes.reflex_node import ReflexNode
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from test_e2e_harness import bridge_command, stop_graph

pytestmark = [pytest.mark.ros, pytest.mark.sim]

RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
SIM_SECONDS = 2.5  # [s] simulated
PUSH_AT = 1.0  # [s] after the start of the record: a 0.05 m/s impulse
WALL_LIMIT = 90.0  # [s]
MARK = 'garbage'  # frame_id of the injected messages (the injector ignores its own)
DEFECTS = {  # kind -> the estimator's reason
    'nan_position': 'non_finite', 'inf_velocity': 'non_finite', 'short': 'length_mismatch',
    'missing': 'missing_joint', 'duplicate': 'duplicate_joint', 'huge_angle': 'out_of_range',
    'old_joints': 'stale_stamp', 'zero_quat': 'bad_quaternion',
    'scaled_quat': 'bad_quaternion', 'nan_gyro': 'non_finite', 'huge_gyro': 'out_of_range',
    'old_imu': 'stale_stamp', 'future_joints': 'future_stamp', 'future_imu': 'future_stamp',
    'wrong_frame': 'wrong_frame'}


@pytest.fixture(scope='module', autouse=True)
def ros():
    pytest.importorskip('pybullet')
    rclpy.init()
    yield
    rclpy.shutdown()


def garbage(kind, joints, rng):
    """Return ``(topic, message)``: a copy of the bridge's joint state with one defect."""
    stamp = joints.header.stamp
    if kind.endswith('quat') or kind in ('nan_gyro', 'huge_gyro', 'old_imu', 'future_imu',
                                         'wrong_frame'):
        imu = Imu()
        imu.header.stamp = stamp
        # The IMU frame of the robot; the defect 'wrong_frame' is an IMU in another frame.
        imu.header.frame_id = MARK if kind == 'wrong_frame' else 'imu_link'
        imu.orientation.w = 1.0
        imu.linear_acceleration.z = 9.81
        if kind == 'zero_quat':
            imu.orientation.w = 0.0
        elif kind == 'scaled_quat':
            imu.orientation.w = float(rng.choice([0.5, 1.5, 1e9]))
        elif kind == 'nan_gyro':
            imu.angular_velocity.y = math.nan
        elif kind == 'huge_gyro':
            imu.angular_velocity.y = 1e6
        elif kind == 'future_imu':
            imu.header.stamp.sec = stamp.sec + 100_000  # 28 h ahead
        else:
            imu.header.stamp.sec = max(0, stamp.sec - 1)  # an old stamp
            if stamp.sec == 0:
                return None
        return 'imu', imu
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = MARK
    msg.name = list(joints.name)
    msg.position = list(joints.position)
    msg.velocity = list(joints.velocity)
    msg.effort = list(joints.effort)
    i = int(rng.integers(0, 4))
    if kind == 'nan_position':
        msg.position[i] = math.nan
    elif kind == 'inf_velocity':
        msg.velocity[i] = -math.inf
    elif kind == 'short':
        msg.velocity = msg.velocity[:-1]
    elif kind == 'missing':
        for field in ('name', 'position', 'velocity', 'effort'):
            values = list(getattr(msg, field))
            del values[i]
            setattr(msg, field, values)
    elif kind == 'duplicate':
        msg.name = msg.name + [msg.name[i]]
        msg.position = list(msg.position) + [0.3]
        msg.velocity = list(msg.velocity) + [0.0]
        msg.effort = list(msg.effort) + [0.0]
    elif kind == 'huge_angle':
        msg.position[i] = 1e12
    elif kind == 'future_joints':
        msg.header.stamp.sec = stamp.sec + 100_000
    else:
        if stamp.sec == 0:
            return None
        msg.header.stamp.sec = stamp.sec - 1
    return 'joints', msg


def test_garbage_interleaved_into_the_live_stream_the_robot_keeps_standing():
    rng = np.random.default_rng(20261212)
    log = tempfile.TemporaryFile(mode='w+')
    bridge = subprocess.Popen(bridge_command('-p', 'mode:=lockstep',
                                             '-p', 'lockstep_timeout:=0.1'),
                              stdout=log, stderr=subprocess.STDOUT, text=True)
    reflex = ReflexNode(parameter_overrides=[Parameter('sensor_timeout', value=5.0)])
    model = reflex.parameters.config.model
    injector = rclpy.create_node('garbage_injector')
    joint_pub = injector.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    imu_pub = injector.create_publisher(Imu, '/imu/data', qos_profile_sensor_data)
    impulse_pub = injector.create_publisher(TwistStamped, '/sim_bridge/impulse', 10)
    record = {'on': False, 'commands': [], 'truth': [], 'sent': {}, 'statuses': []}

    def on_joints(msg):
        if not record['on'] or msg.name == [] or rng.random() > 0.2:
            return
        if msg.header.frame_id == MARK:
            return  # one of ours (garbage comes back on the same topic)
        kind = str(rng.choice(sorted(DEFECTS)))
        made = garbage(kind, msg, rng)
        if made is None:
            return
        topic, bad = made
        (imu_pub if topic == 'imu' else joint_pub).publish(bad)
        record['sent'][kind] = record['sent'].get(kind, 0) + 1

    def on_truth(msg):
        if record['on']:
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            q = msg.pose.pose.orientation
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            record['truth'].append((t, p.x, v.x, 2.0 * math.atan2(q.y, q.w),
                                    msg.twist.twist.angular.y, p.z))

    injector.create_subscription(JointState, '/joint_states', on_joints, qos_profile_sensor_data)
    injector.create_subscription(Odometry, '/sim_bridge/ground_truth', on_truth, RELIABLE)
    injector.create_subscription(
        Float64MultiArray, '/effort_controller/commands',
        lambda m: record['on'] and record['commands'].append(list(m.data)), RELIABLE)
    injector.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: record['statuses'].extend(s for s in m.status
                                            if s.name.startswith('reflex_node:')), 100)
    executor = SingleThreadedExecutor()
    nodes = [injector] + reflex.nodes()
    for node in nodes:
        executor.add_node(node)
    started = time.monotonic()

    def spin_until(predicate, limit):
        deadline = min(time.monotonic() + limit, started + WALL_LIMIT)
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        return predicate()

    try:
        assert spin_until(lambda: bridge.poll() is not None or (
            reflex.sensor_input.ticks > 100 and impulse_pub.get_subscription_count() >= 1
            and joint_pub.get_subscription_count() >= 1), 40.0), 'the reflex never ticked'
        assert bridge.poll() is None, 'sim_bridge died'
        # Start from rest: pause the reflex, let the bridge wait for the command of its
        # last state, answer only states after it, reset (as test_e2e_harness does).
        reset = injector.create_client(Trigger, '/sim_bridge/reset')
        assert spin_until(reset.service_is_ready, 10.0)
        reflex.ignore_ticks_until(math.inf)
        spin_until(lambda: False, 0.05)
        est = reflex.sensor_input.estimator
        reflex.ignore_ticks_until(est.last_joint_stamp)
        future = reset.call_async(Trigger.Request())
        assert spin_until(future.done, 10.0) and future.result().success
        counts_before = est.rejection_counts()
        record['on'] = True
        spin_until(lambda: len(record['truth']) > 0, 10.0)
        t0 = record['truth'][0][0]
        assert spin_until(lambda: record['truth'][-1][0] - t0 >= PUSH_AT, 40.0)
        push = TwistStamped()
        push.twist.linear.x = 0.05
        impulse_pub.publish(push)
        assert spin_until(lambda: record['truth'][-1][0] - t0 >= SIM_SECONDS, 60.0), \
            f'only {record["truth"][-1][0] - t0:.2f} s simulated'
        record['on'] = False
        spin_until(lambda: False, 0.3)  # let the last garbage arrive
        counts = est.rejection_counts()
        diag_counts = {f'rejected_{k}': str(v) for k, v in counts.items() if v}

        def shown():
            if not record['statuses']:
                return False
            values = {kv.key: kv.value for kv in record['statuses'][-1].values}
            return all(values.get(k) == v for k, v in diag_counts.items())
        assert spin_until(shown, 5.0), diag_counts
    finally:
        stop_graph(executor, nodes, bridge, log)

    # The robot stayed up and ended at rest (ground truth).
    truth = np.array(record['truth'])
    peak = int(np.argmax(np.abs(truth[:, 3])))
    assert np.all(np.abs(truth[:, 3]) < 0.2), \
        f'peak pitch {truth[peak, 3]:.3f} rad at {truth[peak, 0] - t0:.3f} s'
    assert np.all(truth[:, 5] > 0.35), f'lowest CoM {truth[:, 5].min():.3f} m'
    omega = reflex.classifier.config.shared.lipfm.omega
    assert abs(omega * truth[-1, 1] + truth[-1, 2]) < 0.05  # the feet stand at x = 0
    pushed = truth[truth[:, 0] - t0 > PUSH_AT + 0.01]
    assert pushed[:, 2].max() > 0.03  # the push happened
    # Every command finite and within its limit; the reflex kept commanding.
    commands = np.array(record['commands'])
    assert commands.shape[1] == 4 and np.all(np.isfinite(commands))
    assert np.all(np.abs(commands[:, [0, 2]]) <= model.hip_torque_limit / 2.0)
    assert np.all(np.abs(commands[:, [1, 3]]) <= model.knee_torque_limit)
    # Fewer commands than steps only where a tick was dropped (a bad IMU sample between a
    # joint sample and its IMU sample) and the bridge stepped on its lockstep timeout.
    assert len(commands) >= 0.5 * len(truth), (len(commands), len(truth))
    # Each defect that arrived was rejected under its reason, and only those reasons moved.
    sent = record['sent']
    assert sum(sent.values()) >= 50, sent
    by_reason = {}
    for kind, n in sent.items():
        by_reason[DEFECTS[kind]] = by_reason.get(DEFECTS[kind], 0) + n
    moved = {k: counts[k] - counts_before[k] for k in counts if counts[k] != counts_before[k]}
    assert set(moved) <= set(by_reason), (moved, by_reason)
    for reason, n in moved.items():
        assert n <= by_reason[reason], (reason, n, by_reason)
    assert sum(moved.values()) >= 0.5 * sum(sent.values()), (moved, sent)
    print(f'\ngarbage sent {sum(sent.values())} {sent}; rejected {moved}; '
          f'{len(commands)} commands for {len(truth)} steps; peak |pitch| '
          f'{np.abs(truth[:, 3]).max():.4f} rad, min CoM z {truth[:, 5].min():.4f} m')
    assert reflex.commands_per_tick_violations == 0
