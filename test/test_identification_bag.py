"""
The bag front end of the identification: a recorded SEA run read back gives the same fit.

The bag is written by ``rosbags.rosbag2.Writer`` directly, with the ROS 2
Jazzy typestore (as ``ros2 bag record -s mcap`` writes one: a directory with
``metadata.yaml`` and the ``.mcap``), not by the project's code; the
identification reads the directory and the bare ``.mcap`` file alike.
"""

import math
from pathlib import Path

from hip_reflex.control.control_defaults import tuned_gain
from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
from hip_reflex.estimation.identification import IdentificationError, identify_lipfm
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import joint_efforts
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

STORE = get_typestore(Stores.ROS2_JAZZY)
TOPICS = {'/joint_states': 'sensor_msgs/msg/JointState', '/imu/data': 'sensor_msgs/msg/Imu',
          '/effort_controller/commands': 'std_msgs/msg/Float64MultiArray'}


def _header(t):
    sec = int(math.floor(t))
    return STORE.types['std_msgs/msg/Header'](
        stamp=STORE.types['builtin_interfaces/msg/Time'](
            sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id='')


def _vector(type_name, values):
    return STORE.types[type_name](*map(float, values))


class _RosbagsBag:
    """A bag written by rosbags alone: one connection per topic, CDR from the typestore."""

    def __init__(self, path, topics):
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {topic: self.writer.add_connection(topic, msgtype, typestore=STORE)
                            for topic, msgtype in topics.items()}

    def write(self, topic, message, ns):
        connection = self.connections[topic]
        self.writer.write(connection, ns, STORE.serialize_cdr(message, connection.msgtype))

    def close(self):
        self.writer.close()


def record(path, seconds=3.0):
    """Excite the SEA biped under the LQR; write a bag; return the in-memory arrays."""
    pytest.importorskip('pybullet')
    from sim_bridge.plant import BipedPlant
    types = STORE.types
    model = RobotModel()
    params = model.lipfm_params()
    gain = tuned_gain(params)
    estimator = Estimator(model)
    rows = []
    bag = _RosbagsBag(path, TOPICS)
    zeros = np.zeros(9)
    with BipedPlant() as plant:
        obs = plant.reset()
        for _ in range(int(round(seconds / plant.time_step))):
            j, imu = obs.joints, obs.imu
            t = obs.time
            ns = int(round(t * 1e9))
            bag.write('/joint_states', types['sensor_msgs/msg/JointState'](
                header=_header(t), name=list(j.names), position=np.array(j.position, float),
                velocity=np.array(j.velocity, float), effort=np.array(j.effort, float)), ns)
            q, w, a = imu.orientation_xyzw, imu.angular_velocity_body, \
                imu.linear_acceleration_body
            bag.write('/imu/data', types['sensor_msgs/msg/Imu'](
                header=_header(t), orientation=_vector('geometry_msgs/msg/Quaternion', q),
                orientation_covariance=zeros,
                angular_velocity=_vector('geometry_msgs/msg/Vector3', w),
                angular_velocity_covariance=zeros,
                linear_acceleration=_vector('geometry_msgs/msg/Vector3', a),
                linear_acceleration_covariance=zeros), ns)
            estimator.update_joints(JointSample(t, j.names, j.position, j.velocity, j.effort))
            estimator.update_imu(ImuSample(t, q, w, a))
            s = estimator.state
            u = 4.0 * math.sin(2.0 * math.pi * 1.3 * t) + 2.0 * math.sin(2.0 * math.pi * 3.7 * t)
            tau = max(-20.0, min(20.0, -(gain[0] * s.x + gain[1] * s.x_dot + gain[2] * s.theta
                                         + gain[3] * s.theta_dot) + u))
            efforts = joint_efforts(model, tau, s.theta, s.q_hip, s.q_knee, s.x, s.z, s.z_dot)
            bag.write('/effort_controller/commands', types['std_msgs/msg/Float64MultiArray'](
                layout=types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
                data=np.array(efforts, float)), ns)
            rows.append((t, s.x, s.x_dot, s.theta, s.theta_dot, tau))
            obs = plant.step(efforts)
    bag.close()
    return np.array(rows)


def test_bag_round_trip_gives_the_in_memory_arrays_and_fit(tmp_path):
    from hip_reflex.eval.identification_bag import arrays_from_bag, identify_bag
    path = tmp_path / 'excitation'
    direct = record(path)
    assert (path / 'metadata.yaml').is_file()
    (storage,) = path.glob('*.mcap')
    arrays = arrays_from_bag(path)
    assert arrays['t'].size == direct.shape[0]
    for i, name in enumerate(('t', 'x', 'x_dot', 'theta', 'theta_dot', 'tau')):
        assert np.allclose(arrays[name], direct[:, i], rtol=0.0, atol=1e-9), name
    from_file = arrays_from_bag(storage)  # the bare .mcap file gives the same
    assert all(np.array_equal(from_file[k], arrays[k]) for k in arrays)
    from_bag = identify_bag(path)
    expected = identify_lipfm(*direct.T)
    assert from_bag.omega == pytest.approx(expected.omega, rel=1e-9)
    assert from_bag.inertia == pytest.approx(expected.inertia, rel=1e-9)
    assert from_bag.inertia == pytest.approx(1.6, rel=0.03)  # the simulated trunk


def test_the_cli_prints_the_lipfm_factors_for_the_robot_of_the_params_file(tmp_path):
    """scripts/identify_bag.py on a recorded directory: the lipfm.*_scale to put in the YAML."""
    import subprocess
    import sys
    from hip_reflex.control.control_defaults import lipfm_scale
    from hip_reflex.eval.identification_bag import identify_bag
    path = tmp_path / 'excitation'
    record(path)
    script = Path(__file__).resolve().parents[1] / 'scripts' / 'identify_bag.py'
    out = subprocess.run([sys.executable, str(script), str(path)], capture_output=True,
                         text=True, timeout=300, check=True).stdout
    printed = dict(line.split(': ') for line in out.splitlines() if line.startswith('lipfm.'))
    model = RobotModel()  # config/reflex.yaml's robot
    ident = identify_bag(path, model)
    expected = lipfm_scale(ident.lipfm_params(model.hip_torque_limit), model)
    names = ('lipfm.mass_scale', 'lipfm.com_height_scale', 'lipfm.inertia_scale')
    assert [float(printed[n]) for n in names] == pytest.approx(expected, rel=1e-6)


def test_bag_without_commands_is_rejected(tmp_path):
    from hip_reflex.eval.identification_bag import arrays_from_bag
    path = tmp_path / 'empty'
    bag = _RosbagsBag(path, {'/joint_states': TOPICS['/joint_states']})
    empty = np.zeros(0)
    bag.write('/joint_states', STORE.types['sensor_msgs/msg/JointState'](
        header=_header(0.0), name=[], position=empty, velocity=empty, effort=empty), 0)
    bag.close()
    with pytest.raises(IdentificationError, match='no messages on /imu/data'):
        arrays_from_bag(path)


def test_a_missing_bag_is_refused_by_name(tmp_path):
    from hip_reflex.eval.bag import BagError
    from hip_reflex.eval.identification_bag import arrays_from_bag
    with pytest.raises(BagError, match='no bag at .*nowhere'):
        arrays_from_bag(tmp_path / 'nowhere')
