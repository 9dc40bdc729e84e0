"""
Episode replay from a bag that ``rosbags.rosbag2.Writer`` wrote directly (not the project).

The bag is a directory as ``ros2 bag record -s mcap`` writes one, with the
demo's topics; the episode read back must hold exactly the values written:
the ground truth relative to the foot, the hip torque of the commands, the
classifier's disturbance and the plan.
"""

import math

from hip_reflex.eval.scenarios import SCENARIOS
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
PUSH = 5.0  # the pushed state's stamp [s]
STEP_NS = 1_000_000
TOPICS = {'/sim_bridge/ground_truth': 'nav_msgs/msg/Odometry',
          '/sim_bridge/foot': 'geometry_msgs/msg/PointStamped',
          '/effort_controller/commands': 'std_msgs/msg/Float64MultiArray',
          '/disturbance_classifier/disturbance': 'std_msgs/msg/Float64MultiArray',
          '/primitive_generator/plan': 'trajectory_msgs/msg/JointTrajectory',
          '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}


def _header(ns):
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=ns // 10**9, nanosec=ns % 10**9), frame_id='odom')


def _duration(seconds):
    ns = int(round(seconds * 1e9))
    return T['builtin_interfaces/msg/Duration'](sec=ns // 10**9, nanosec=ns % 10**9)


def _labelled(labels, values):
    dims = [T['std_msgs/msg/MultiArrayDimension'](label=label, size=1, stride=1)
            for label in labels]
    return T['std_msgs/msg/Float64MultiArray'](
        layout=T['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=0),
        data=np.array(values, float))


def _truth(ns, x, x_dot, pitch, pitch_rate, z):
    vector, point = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Point']
    pose = T['geometry_msgs/msg/Pose'](position=point(x=x, y=0.0, z=z), orientation=T[
        'geometry_msgs/msg/Quaternion'](x=0.0, y=math.sin(pitch / 2), z=0.0,
                                        w=math.cos(pitch / 2)))
    twist = T['geometry_msgs/msg/Twist'](linear=vector(x=x_dot, y=0.0, z=0.0),
                                         angular=vector(x=0.0, y=pitch_rate, z=0.0))
    return T['nav_msgs/msg/Odometry'](
        header=_header(ns), child_frame_id='trunk',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=twist,
                                                         covariance=np.zeros(36)))


def _write(path, samples, foot_x):
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {topic: writer.add_connection(topic, msgtype, typestore=STORE)
                   for topic, msgtype in TOPICS.items()}

    def write(topic, ns, message):
        connection = connections[topic]
        writer.write(connection, ns, STORE.serialize_cdr(message, connection.msgtype))

    push_ns = int(PUSH * 1e9)
    for k, (x, x_dot, pitch, pitch_rate, z, efforts) in enumerate(samples):
        ns = push_ns + k * STEP_NS
        write('/sim_bridge/ground_truth', ns, _truth(ns, x, x_dot, pitch, pitch_rate, z))
        write('/sim_bridge/foot', ns, T['geometry_msgs/msg/PointStamped'](
            header=_header(ns), point=T['geometry_msgs/msg/Point'](x=foot_x, y=0.0, z=0.0)))
        write('/effort_controller/commands', ns + 200_000, T['std_msgs/msg/Float64MultiArray'](
            layout=T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
            data=np.array(efforts, float)))
    write('/disturbance_classifier/disturbance', push_ns + STEP_NS,
          _labelled(['stamp [s]', 'kind [1=STB 2=ATB 3=UTB 4=PRATT]'], [PUSH, 2.0]))
    points = [T['trajectory_msgs/msg/JointTrajectoryPoint'](
        positions=np.zeros(0), velocities=np.zeros(0), accelerations=np.zeros(0),
        effort=np.zeros(0), time_from_start=_duration(t)) for t in (0.0, 0.1, 0.3, 0.4)]
    write('/primitive_generator/plan', push_ns + STEP_NS, T['trajectory_msgs/msg/JointTrajectory'](
        header=_header(push_ns + STEP_NS), joint_names=[], points=points))
    status = T['diagnostic_msgs/msg/DiagnosticStatus'](
        level=b'\x00'[0], name='primitive_generator: plan', message='', hardware_id='',
        values=[T['diagnostic_msgs/msg/KeyValue'](key='solve_time_us', value='42.5'),
                T['diagnostic_msgs/msg/KeyValue'](key='kind', value='ATB')])
    write('/diagnostics', push_ns + STEP_NS, T['diagnostic_msgs/msg/DiagnosticArray'](
        header=_header(push_ns + STEP_NS), status=[status]))
    writer.close()


def test_the_episode_holds_what_the_rosbags_bag_holds(tmp_path):
    pytest.importorskip('pybullet')  # episode_from_bag reads the simulator's fall limits
    from hip_reflex.eval.episode_from_bag import DEFAULT_JOINTS, episode_from_bag
    hips = [i for i, name in enumerate(DEFAULT_JOINTS) if 'hip' in name]
    rng = np.random.default_rng(3)
    samples = []
    for _ in range(50):
        efforts = rng.uniform(-5.0, 5.0, len(DEFAULT_JOINTS))
        samples.append((0.30 + rng.uniform(-0.01, 0.01), rng.uniform(-0.2, 0.2),
                        rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0), 0.42, efforts))
    path = tmp_path / 'ATB_lqr'
    foot_x = 0.29
    _write(path, samples, foot_x)
    episode = episode_from_bag(path, SCENARIOS['ATB'], 'lqr', PUSH, omega=4.9)
    assert episode.t == pytest.approx(np.arange(50) * 1e-3, abs=1e-9)
    assert episode.x == pytest.approx([s[0] - foot_x for s in samples], abs=1e-12)
    assert episode.x_dot == pytest.approx([s[1] for s in samples], abs=1e-12)
    assert episode.theta == pytest.approx([s[2] for s in samples], abs=1e-12)
    assert episode.theta_dot == pytest.approx([s[3] for s in samples], abs=1e-12)
    assert episode.tau == pytest.approx([-sum(s[5][i] for i in hips) for s in samples],
                                        abs=1e-12)
    assert episode.command_t == pytest.approx(np.arange(50) * 1e-3 + 2e-4, abs=1e-9)
    assert episode.disturbance['stamp [s]'] == PUSH
    plan = episode.plan
    assert (plan.kind, plan.T, plan.a, plan.b) == ('ATB', pytest.approx(0.4),
                                                   pytest.approx(0.25), pytest.approx(0.75))
    assert plan.solve_time_us == 42.5 and plan.start == pytest.approx(1e-3)
    assert not episode.fell
