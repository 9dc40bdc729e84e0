"""
The observer node of a live trial: what it records of the running graph, and how it pushes.

:class:`TrialObserver` is one rclpy node in its own context on the C++
EventsExecutor.  It records the simulator's ground truth (the CoM relative
to the foot), the effort commands (by wall-clock receive time) and
``/diagnostics``, pushes the robot on ``/sim_bridge/impulse`` or ``/push``
and calls ``/sim_bridge/reset`` after a fall.
"""

import math
import time

from hip_reflex.eval.trial_types import Push


class TrialObserver:
    """The observer node (its own rclpy context) with what it recorded."""

    def __init__(self):
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.experimental import EventsExecutor
        from std_msgs.msg import Float64MultiArray
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('live_trial_observer', context=self.context)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.truth = []  # (t, com x, x_dot, theta, theta_dot, com z)
        self.foot_x = {}  # sim time -> foot x (the most recent few)
        self.last_foot_x = math.nan
        self.commands = []  # (wall, efforts)
        self.diagnostics = {}
        self.max_speed = 0.0
        self.max_height = 0.0
        self.node.create_subscription(Odometry, '/sim_bridge/ground_truth', self._on_truth,
                                      reliable)
        self.node.create_subscription(PointStamped, '/sim_bridge/foot', self._on_foot,
                                      reliable)
        self.node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                                      self._on_command, reliable)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      reliable)
        self.impulse_pub = self.node.create_publisher(TwistStamped, '/sim_bridge/impulse',
                                                      reliable)
        self.push_pub = self.node.create_publisher(WrenchStamped, '/push', reliable)
        self._twist, self._wrench = TwistStamped, WrenchStamped
        # The C++ EventsExecutor: recording 1 kHz ground truth on a Python wait-set
        # executor would take a core of its own from the two processes under test.
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_truth(self, msg) -> None:
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        q = msg.pose.pose.orientation
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        x_rel = p.x - self.last_foot_x
        self.truth.append((t, x_rel, v.x, 2.0 * math.atan2(q.y, q.w), msg.twist.twist.angular.y,
                           p.z))
        speed = math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z)
        self.max_speed = max(self.max_speed, speed) if math.isfinite(speed) else math.inf
        self.max_height = max(self.max_height, p.z) if math.isfinite(p.z) else math.inf

    def _on_foot(self, msg) -> None:
        self.last_foot_x = msg.point.x

    def _on_command(self, msg) -> None:
        self.commands.append((time.monotonic(), tuple(msg.data)))

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            name = status.name.split(':')[0].strip()
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics.setdefault(name, []).append(
                (int.from_bytes(status.level, 'little') if isinstance(status.level, bytes)
                 else int(status.level), status.message, values))

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall-clock time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate, limit: float) -> bool:
        """Spin until ``predicate()`` holds or ``limit`` [s] passed; return ``predicate()``."""
        end = time.monotonic() + limit
        while not predicate() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def send(self, push: Push) -> None:
        """Publish ``push`` (an impulse or a wrench)."""
        if push.kind == 'impulse':
            msg = self._twist()
            msg.twist.linear.x = float(push.delta_x_dot)
            msg.twist.angular.y = float(push.delta_theta_dot)
            self.impulse_pub.publish(msg)
        else:
            msg = self._wrench()
            msg.header.frame_id = 'world'
            msg.wrench.force.x = float(push.force_x)
            msg.wrench.torque.y = float(push.torque_y)
            self.push_pub.publish(msg)

    def reset_simulator(self, limit: float) -> None:
        """Call ``/sim_bridge/reset`` (after a fall) and wait for the answer."""
        from std_srvs.srv import Trigger
        client = self.node.create_client(Trigger, '/sim_bridge/reset')
        try:
            if self.spin_until(client.service_is_ready, limit):
                future = client.call_async(Trigger.Request())
                self.spin_until(future.done, limit)
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        """Shut the executor down, destroy the node, end the context."""
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
