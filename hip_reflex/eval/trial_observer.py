"""
The observer node of a live trial: what it records of the running graph, and how it pushes.

:class:`TrialObserver` is one rclpy node in its own context on the C++
EventsExecutor.  It records the simulator's ground truth (the CoM relative
to the foot), the effort commands (by wall-clock receive time) and
``/diagnostics``, pushes the robot on ``/sim_bridge/impulse`` or ``/push``
and calls ``/sim_bridge/reset`` after a fall.

The three 1 kHz topics are taken as bytes (``raw=True``) and read, when
asked for, by :mod:`hip_reflex.nodes.wire`: as rclpy message objects they
cost the observer about half a core, on the two cores it shares with the
simulator and the reflex it watches (measured 52 % against 27 %), and an
observer should not be what makes the reflex late.
"""

import math
import time

from hip_reflex.eval.trial_types import Push

_TRUTH, _FOOT = 0, 1  # tags of the raw state messages, kept in arrival order
#: Wall time [s] between two checks of a spin_until predicate.
_CHECK_PERIOD = 0.005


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
        from hip_reflex.nodes import wire
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('live_trial_observer', context=self.context)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self._truth = []  # (t, com x, x_dot, theta, theta_dot, com z)
        self._last_foot_x = math.nan
        self._commands = []  # (wall, efforts)
        self._state_raw = []  # (tag, bytes) of the ground truth and foot, as they came
        self._command_raw = []  # (wall, bytes)
        self._read_truth, self._read_foot = wire.odometry_from_bytes, wire.point_stamped_from_bytes
        self._read_command = wire.float64_array_from_bytes
        self.diagnostics = {}
        self._max_speed = 0.0
        self._max_height = 0.0
        state = self._state_raw.append
        self.node.create_subscription(Odometry, '/sim_bridge/ground_truth',
                                      lambda data: state((_TRUTH, data)), reliable, raw=True)
        self.node.create_subscription(PointStamped, '/sim_bridge/foot',
                                      lambda data: state((_FOOT, data)), reliable, raw=True)
        commands = self._command_raw.append
        self.node.create_subscription(Float64MultiArray, '/effort_controller/commands',
                                      lambda data: commands((time.monotonic(), data)),
                                      reliable, raw=True)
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

    @property
    def truth(self):
        """Return the ground truth: t [s], CoM x from the foot [m], x_dot, theta, theta_dot, z."""
        self._read_state()
        return self._truth

    @property
    def last_foot_x(self) -> float:
        """Return the foot's x [m] (world) of the last foot message (NaN before the first)."""
        self._read_state()
        return self._last_foot_x

    @property
    def max_speed(self) -> float:
        """Return the largest CoM speed [m/s] of the ground truth (inf if one was not finite)."""
        self._read_state()
        return self._max_speed

    @property
    def max_height(self) -> float:
        """Return the largest CoM height [m] of the ground truth (inf if one was not finite)."""
        self._read_state()
        return self._max_height

    @property
    def commands(self):
        """Return the effort commands so far: (wall-clock receive time [s], efforts)."""
        raw, self._command_raw[:] = list(self._command_raw), []
        for wall, data in raw:
            self._commands.append((wall, self._read_command(data)))
        return self._commands

    def _read_state(self) -> None:
        """Read the ground truth and foot messages that came since the last call."""
        raw, self._state_raw[:] = list(self._state_raw), []
        for tag, data in raw:
            if tag == _FOOT:
                self._last_foot_x = self._read_foot(data)[1][0]
                continue
            t, p, q, v, w = self._read_truth(data)
            self._truth.append((t, p[0] - self._last_foot_x, v[0],
                                2.0 * math.atan2(q[1], q[3]), w[1], p[2]))
            speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            self._max_speed = max(self._max_speed, speed) if math.isfinite(speed) else math.inf
            self._max_height = max(self._max_height, p[2]) if math.isfinite(p[2]) else math.inf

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
            check = min(end, time.monotonic() + _CHECK_PERIOD)
            while time.monotonic() < check:  # the predicate reads what came: not per message
                self.executor.spin_once(timeout_sec=max(0.0, check - time.monotonic()))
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
