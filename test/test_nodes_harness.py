"""
Shared test harness of the node tests (no tests of its own).

A ``Harness`` is a feeder node plus an executor with the nodes under test:
it publishes ``/joint_states`` and ``/imu/data`` of a standing robot in a
chosen LIPFM state (``hip_reflex.nodes.synthetic``) over real DDS, one tick at
a time, and records everything the reflex publishes.  Every wait is bounded
in time; nothing asserts on timing.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from hip_reflex.nodes.synthetic import sensor_messages
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def static_knee_effort(model, q_hip, q_knee, theta=0.0):
    """
    Knee effort [N m] that holds the robot at rest (independent statics).

    Shank moment balance about the knee with the ground carrying M g / 2 per
    leg at the foot and the shank's weight at mid-shank (conventions.md: the
    knee effort acts on the shank, positive about +y; the moment of a force
    (F_x, F_z) at (r_x, r_z) about +y is r_z F_x - r_x F_z):
    ``u + l2 sin(phi2) M g / 2 - (l2 / 2) sin(phi2) m2 g = 0``.
    """
    phi2 = theta + q_hip + q_knee
    total = model.total_mass
    l2 = model.shank_length
    return -l2 * math.sin(phi2) * (total - model.shank_mass) * model.gravity / 2.0


class Harness:
    """Feed sensor ticks to the nodes under test and record their outputs."""

    def __init__(self, model, nodes, estimator_of=None, namespace=''):
        self.model = model
        # The robot's topics are relative: under a namespace they are /<namespace>/...
        ns = f'/{namespace}' if namespace else ''
        self.node = rclpy.create_node('test_feeder' + (f'_{namespace}' if namespace else ''))
        self.joint_pub = self.node.create_publisher(JointState, ns + '/joint_states',
                                                    qos_profile_sensor_data)
        self.imu_pub = self.node.create_publisher(Imu, ns + '/imu/data', qos_profile_sensor_data)
        self.commands = []
        self.disturbances = []
        self.plans = []
        self.active = []
        self.states = []
        self.statuses = {}
        n = self.node
        n.create_subscription(Float64MultiArray, ns + '/effort_controller/commands',
                              lambda m: self.commands.append(list(m.data)), RELIABLE)
        n.create_subscription(Float64MultiArray, ns + '/disturbance_classifier/disturbance',
                              self.disturbances.append, RELIABLE)
        n.create_subscription(Float64MultiArray, ns + '/disturbance_classifier/state',
                              self.states.append, 100)
        n.create_subscription(JointTrajectory, ns + '/primitive_generator/plan',
                              self.plans.append, LATCHED)
        n.create_subscription(Bool, ns + '/primitive_generator/active',
                              lambda m: self.active.append(m.data), LATCHED)
        n.create_subscription(DiagnosticArray, ns + '/diagnostics', self._on_diagnostics, 100)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        for node in nodes:
            self.executor.add_node(node)
        self._estimator_of = estimator_of  # callable -> the estimator under test (in-process)
        self.wait_for_subscribers()

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.statuses.setdefault(status.name.split(':')[0], []).append(status)

    def wait_for_subscribers(self, timeout=10.0):
        """Spin until the publishers are matched (discovery), bounded."""
        self.spin_until(lambda: self.joint_pub.get_subscription_count() > 0
                        and self.imu_pub.get_subscription_count() > 0, timeout)

    def spin_until(self, predicate, timeout=3.0):
        """Spin until ``predicate()``; return whether it came true in time."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def spin_for(self, seconds):
        """Spin for a wall-clock duration."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)

    def publish(self, stamp, **state):
        """Publish the IMU and joint messages of one tick (no waiting)."""
        joints, imu = sensor_messages(self.model, stamp, **state)
        self.imu_pub.publish(imu)
        self.joint_pub.publish(joints)

    def tick(self, stamp, expect_command=True, joints=None, imu=None, **state):
        """
        Feed one tick; return the commands it produced.

        The IMU goes first; when the estimator under test is in-process the
        feeder waits until it took the IMU sample, so the tick uses it.
        """
        built_joints, built_imu = sensor_messages(self.model, stamp, **state)
        joints = joints or built_joints
        imu = imu or built_imu
        before = len(self.commands)
        if self._estimator_of is not None:
            seen = self._estimator_of().accepted_imu + self._estimator_of().rejected
            self.imu_pub.publish(imu)
            self.spin_until(lambda: self._estimator_of().accepted_imu
                            + self._estimator_of().rejected > seen, 2.0)
        else:
            self.imu_pub.publish(imu)
            self.spin_for(0.002)
        self.joint_pub.publish(joints)
        if expect_command:
            self.spin_until(lambda: len(self.commands) > before, 3.0)
        else:
            self.spin_for(0.02)
        return self.commands[before:]

    def last_status(self, node_name):
        """Return the last diagnostic status of a node (or None)."""
        statuses = self.statuses.get(node_name)
        return statuses[-1] if statuses else None

    def close(self):
        """Destroy the feeder node."""
        self.executor.remove_node(self.node)
        self.node.destroy_node()


def status_values(status):
    """Return a status's key values as a dict."""
    return {kv.key: kv.value for kv in status.values}
