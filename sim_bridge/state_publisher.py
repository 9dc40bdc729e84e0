"""
Publishing the simulated robot's state: ``/clock``, IMU, joint states, ground truth, foot.

:class:`StatePublisher` publishes the state messages as the CDR bytes of
:mod:`sim_bridge.state_messages` (a message object costs more to fill and
convert than the publish itself) in a fixed order at the end of each control
period; ``/clock`` only every ``clock_period_steps`` steps, the evaluation
topics only while someone listens.
"""

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sim_bridge.bridge_config import BridgeConfig
from sim_bridge.observation import Observation
from sim_bridge.state_messages import (foot_bytes, ground_truth_bytes, imu_bytes, ImuVariances,
                                       joint_state_bytes)


class StatePublisher:
    """
    Serialize and publish the state messages of one observation.

    Parameters
    ----------
    joint_pub, imu_pub, clock_pub, truth_pub, foot_pub : rclpy.publisher.Publisher
        The node's publishers of ``/joint_states``, ``/imu/data``, ``/clock``,
        ``~/ground_truth`` and ``~/foot``.
    time_step_ns : int
        The physics step [ns] (``/clock`` decimation).

    """

    def __init__(self, joint_pub, imu_pub, clock_pub, truth_pub, foot_pub, time_step_ns: int):
        self._joint_pub, self._imu_pub, self._clock_pub = joint_pub, imu_pub, clock_pub
        self._truth_pub, self._foot_pub = truth_pub, foot_pub
        self._time_step_ns = time_step_ns
        self._clock_msg = ClockMsg()
        self._variances = (None, None)  # (config, ImuVariances) of the IMU message
        self._clock_published_ns = -1  # [ns] sim time of the last /clock

    def publish(self, obs: Observation, sim_ns: int, stamp: Time, cfg: BridgeConfig,
                force_clock: bool = False) -> None:
        """Publish ``obs`` at bridge time ``sim_ns`` [ns] (``stamp``); ``/clock`` if due."""
        # Order: /clock first (every clock_period_steps; a sim-time controller
        # reading now() on the joint state then sees tick k), the IMU before the
        # joint state (a controller triggered by /joint_states usually has the IMU
        # sample of the same tick; DDS does not order across topics), ground truth last.
        if force_clock or sim_ns - self._clock_published_ns >= \
                cfg.clock_period_steps * self._time_step_ns:
            self._clock_published_ns = sim_ns
            self._clock_msg.clock = stamp
            self._clock_pub.publish(self._clock_msg)
        if self._variances[0] is not cfg:  # built once per configuration
            self._variances = (cfg, ImuVariances(
                cfg.imu_orientation_variance, cfg.imu_angular_velocity_variance,
                cfg.imu_linear_acceleration_variance))
        self._imu_pub.publish(imu_bytes(obs.imu, stamp, cfg.imu_frame_id, self._variances[1]))
        self._joint_pub.publish(joint_state_bytes(obs.joints, stamp, cfg.joints))
        # The evaluation topics only while heard: a publish costs ~25 us even unheard.
        if self._truth_pub.get_subscription_count():
            self._truth_pub.publish(ground_truth_bytes(
                obs.truth, stamp, cfg.world_frame_id, cfg.com_frame_id))
        if self._foot_pub.get_subscription_count():
            self._foot_pub.publish(foot_bytes(obs.truth, stamp, cfg.world_frame_id))
