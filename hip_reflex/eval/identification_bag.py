"""
Bag front end of the LIPFM identification, ROS-free.

A user records their robot standing under the LQR with an excitation (joint
states, IMU, effort commands: the package's topics, docs/interfaces.md) into a
bag (``ros2 bag record``, or :class:`hip_reflex.eval.bag_recorder.BagRecorder`);
:func:`arrays_from_bag` replays the joint and IMU samples through the
package's :class:`hip_reflex.estimation.estimator.Estimator` in stamp order and pairs
each estimate with the hip torque last commanded (``tau = -(u_left_hip +
u_right_hip)``, docs/conventions.md), resampled on a uniform grid;
:func:`identify_bag` fits them with :func:`hip_reflex.estimation.identification.identify_lipfm`.

The bag is read with rosbags (:func:`hip_reflex.eval.bag.read_topics`): a
bag directory or a single ``.mcap`` file.
"""

from hip_reflex.estimation.estimator import Estimator, ImuSample, JointSample
from hip_reflex.estimation.identification import IdentificationError, identify_lipfm
from hip_reflex.eval.bag import read_topics
from hip_reflex.model.robot_model import RobotModel
import numpy as np

__all__ = ['arrays_from_bag', 'identify_bag']


def _stamp(header):
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def arrays_from_bag(path, model=None, *, joint_topic='/joint_states', imu_topic='/imu/data',
                    command_topic='/effort_controller/commands', joints=None):
    """
    Estimated state and commanded hip torque from a bag, on a uniform time grid.

    Parameters
    ----------
    path : str or Path
        The bag directory (as ``ros2 bag record`` writes it) or one ``.mcap`` file.
    model : RobotModel, optional
        The robot (joint names, links); default ``RobotModel()``.
    joint_topic, imu_topic, command_topic : str
        sensor_msgs/JointState, sensor_msgs/Imu, std_msgs/Float64MultiArray.
    joints : sequence of str, optional
        Command order of ``command_topic``; default ``model.joint_names``.

    Returns
    -------
    dict
        ``t, x, x_dot, theta, theta_dot, tau`` as float arrays (the arguments
        of :func:`hip_reflex.estimation.identification.identify_lipfm`).  Commands carry
        no stamp: their log (receive) time is used, held until the next.

    Raises
    ------
    IdentificationError
        If a topic is missing or too few samples are estimated.

    """
    model = RobotModel() if model is None else model
    joints = tuple(model.joint_names if joints is None else joints)
    hips = [i for i, name in enumerate(joints) if 'hip' in name]
    samples = []
    commands = []
    for topic, log_ns, msg in read_topics(path, [joint_topic, imu_topic, command_topic]):
        if topic == joint_topic:
            samples.append((_stamp(msg.header), 0, JointSample(
                _stamp(msg.header), tuple(msg.name), tuple(msg.position), tuple(msg.velocity),
                tuple(msg.effort))))
        elif topic == imu_topic:
            o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
            samples.append((_stamp(msg.header), 1, ImuSample(
                _stamp(msg.header), (o.x, o.y, o.z, o.w), (w.x, w.y, w.z), (a.x, a.y, a.z))))
        elif len(msg.data) == len(joints):
            commands.append((log_ns * 1e-9, -sum(float(msg.data[i]) for i in hips)))
    for name, count in ((joint_topic, sum(1 for s in samples if s[1] == 0)),
                        (imu_topic, sum(1 for s in samples if s[1] == 1)),
                        (command_topic, len(commands))):
        if count == 0:
            raise IdentificationError(f'the bag {str(path)!r} has no messages on {name}')
    samples.sort(key=lambda item: (item[0], item[1]))
    commands.sort()
    estimator = Estimator(model)
    rows = []
    for i, (stamp, kind, sample) in enumerate(samples):
        if kind == 0:
            estimator.update_joints(sample)
        else:
            estimator.update_imu(sample)
        state = estimator.state
        last_of_stamp = i + 1 == len(samples) or samples[i + 1][0] != stamp
        if last_of_stamp and state is not None and state.stamp == stamp:
            rows.append((stamp, state.x, state.x_dot, state.theta, state.theta_dot))
    if len(rows) < 200:
        raise IdentificationError(f'only {len(rows)} estimated samples in {str(path)!r}')
    data = np.array(rows)
    command_t = np.array([c[0] for c in commands])
    command_tau = np.array([c[1] for c in commands])
    step = float(np.median(np.diff(data[:, 0])))
    grid = np.arange(data[0, 0], data[-1, 0] + 0.5 * step, step)
    out = {'t': grid}
    for i, name in enumerate(('x', 'x_dot', 'theta', 'theta_dot'), start=1):
        out[name] = np.interp(grid, data[:, 0], data[:, i])
    index = np.searchsorted(command_t, grid + 1e-9, side='right') - 1
    out['tau'] = np.where(index >= 0, command_tau[np.clip(index, 0, None)], 0.0)
    return out


def identify_bag(path, model=None, **kwargs):
    """
    Identify the effective LIPFM from a bag (:func:`arrays_from_bag` + ``identify_lipfm``).

    ``kwargs`` go to :func:`arrays_from_bag` (topics, joints).

    Returns
    -------
    hip_reflex.estimation.identification.IdentifiedModel

    """
    arrays = arrays_from_bag(path, model, **kwargs)
    return identify_lipfm(arrays['t'], arrays['x'], arrays['x_dot'], arrays['theta'],
                          arrays['theta_dot'], arrays['tau'])
