"""The MCAP front end of the identification: a recorded SEA run read back gives the same fit."""

import math

from hip_reflex.control.control_defaults import tuned_gain
from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
from hip_reflex.estimation.identification import IdentificationError, identify_lipfm
from hip_reflex.model.robot_model import RobotModel
from hip_reflex.model.virtual_leg import joint_efforts
import numpy as np
import pytest

pytest.importorskip('pybullet')
pytest.importorskip('mcap_ros2')


def _header(t):
    sec = int(math.floor(t))
    return {'stamp': {'sec': sec, 'nanosec': int(round((t - sec) * 1e9))}, 'frame_id': ''}


def record(path, seconds=3.0):
    """Excite the SEA biped under the LQR; write a bag; return the in-memory arrays."""
    from hip_reflex.eval.bag import BagWriter
    from sim_bridge.plant import BipedPlant
    model = RobotModel()
    params = model.lipfm_params()
    gain = tuned_gain(params)
    estimator = Estimator(model)
    rows = []
    with BipedPlant() as plant, BagWriter(path) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        bag.add_topic('/imu/data', 'sensor_msgs/msg/Imu')
        bag.add_topic('/effort_controller/commands', 'std_msgs/msg/Float64MultiArray')
        obs = plant.reset()
        for _ in range(int(round(seconds / plant.time_step))):
            j, imu = obs.joints, obs.imu
            t = obs.time
            ns = int(round(t * 1e9))
            bag.write_message('/joint_states', {
                'header': _header(t), 'name': list(j.names), 'position': list(j.position),
                'velocity': list(j.velocity), 'effort': list(j.effort)}, ns)
            q, w, a = imu.orientation_xyzw, imu.angular_velocity_body, \
                imu.linear_acceleration_body
            bag.write_message('/imu/data', {
                'header': _header(t),
                'orientation': dict(zip('xyzw', map(float, q))),
                'orientation_covariance': [0.0] * 9,
                'angular_velocity': dict(zip('xyz', map(float, w))),
                'angular_velocity_covariance': [0.0] * 9,
                'linear_acceleration': dict(zip('xyz', map(float, a))),
                'linear_acceleration_covariance': [0.0] * 9}, ns)
            estimator.update_joints(JointSample(t, j.names, j.position, j.velocity, j.effort))
            estimator.update_imu(ImuSample(t, q, w, a))
            s = estimator.state
            u = 4.0 * math.sin(2.0 * math.pi * 1.3 * t) + 2.0 * math.sin(2.0 * math.pi * 3.7 * t)
            tau = max(-20.0, min(20.0, -(gain[0] * s.x + gain[1] * s.x_dot + gain[2] * s.theta
                                         + gain[3] * s.theta_dot) + u))
            efforts = joint_efforts(model, tau, s.theta, s.q_hip, s.q_knee, s.x, s.z, s.z_dot)
            bag.write_message('/effort_controller/commands', {
                'layout': {'dim': [], 'data_offset': 0}, 'data': [float(e) for e in efforts]},
                ns)
            rows.append((t, s.x, s.x_dot, s.theta, s.theta_dot, tau))
            obs = plant.step(efforts)
    return np.array(rows)


def test_bag_round_trip_gives_the_in_memory_arrays_and_fit(tmp_path):
    from hip_reflex.eval.identification_bag import arrays_from_bag, identify_bag
    path = tmp_path / 'excitation.mcap'
    direct = record(path)
    arrays = arrays_from_bag(path)
    assert arrays['t'].size == direct.shape[0]
    for i, name in enumerate(('t', 'x', 'x_dot', 'theta', 'theta_dot', 'tau')):
        assert np.allclose(arrays[name], direct[:, i], rtol=0.0, atol=1e-9), name
    from_bag = identify_bag(path)
    expected = identify_lipfm(*direct.T)
    assert from_bag.omega == pytest.approx(expected.omega, rel=1e-9)
    assert from_bag.inertia == pytest.approx(expected.inertia, rel=1e-9)
    assert from_bag.inertia == pytest.approx(1.6, rel=0.03)  # the simulated trunk


def test_bag_without_commands_is_rejected(tmp_path):
    from hip_reflex.eval.bag import BagWriter
    from hip_reflex.eval.identification_bag import arrays_from_bag
    path = tmp_path / 'empty.mcap'
    with BagWriter(path) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        bag.write_message('/joint_states', {'header': _header(0.0), 'name': [], 'position': [],
                                            'velocity': [], 'effort': []}, 0)
    with pytest.raises(IdentificationError, match='no messages on /imu/data'):
        arrays_from_bag(path)
