"""
The effort-command output: final clamp, finiteness guard, publish.

``/effort_controller/commands`` is a std_msgs/Float64MultiArray in the
ros2_control JointGroupEffortController convention: ``data[i]`` is the
effort [N m] of ``joints[i]`` (the ``joints`` parameter, in the role order
left hip, left knee, right hip, right knee), published with reliable QoS.

Right before publishing, every entry goes through :func:`guard_efforts`: a
non-finite value becomes 0 N m and a value beyond its joint limit is clipped.
Upstream code already clips, so the guard should never fire; when it does,
it is counted (``guard_nonfinite``, ``guard_clamped`` in the diagnostics).
"""

import math
from typing import List, Sequence, Tuple

from hip_reflex.model.robot_model import RobotModel
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

COMMAND_TOPIC = 'effort_controller/commands'  # relative: under the node's namespace
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def joint_limits(model: RobotModel) -> Tuple[float, float, float, float]:
    """Return the effort limits [N m] in joint order (hip, knee, hip, knee)."""
    hip, knee = model.hip_joint_limit, model.knee_torque_limit
    return hip, knee, hip, knee


def guard_efforts(efforts: Sequence[float], limits: Sequence[float]
                  ) -> Tuple[List[float], int, int]:
    """
    Clamp to the limits and replace non-finite entries by zero.

    Returns
    -------
    safe : list of float
        Efforts [N m], finite and ``|safe[i]| <= limits[i]``.
    nonfinite : int
        How many entries were not finite (set to 0).
    clamped : int
        How many entries exceeded their limit (clipped).

    """
    safe, nonfinite, clamped = [], 0, 0
    for value, limit in zip(efforts, limits):
        value = float(value)
        if not math.isfinite(value):
            nonfinite += 1
            value = 0.0
        elif value > limit:
            clamped += 1
            value = limit
        elif value < -limit:
            clamped += 1
            value = -limit
        safe.append(value)
    if len(safe) != len(limits):
        nonfinite += len(limits) - len(safe)
        safe.extend([0.0] * (len(limits) - len(safe)))
    return safe, nonfinite, clamped


class CommandOutput:
    """
    Publisher of guarded effort commands for one node.

    Parameters
    ----------
    node : rclpy.node.Node
    diagnostics : hip_reflex.nodes.diagnostics.DiagnosticsReporter
        Receives the guard counters and ``commands_sent``.

    """

    def __init__(self, node, diagnostics):
        self._publisher = node.create_publisher(Float64MultiArray, COMMAND_TOPIC, COMMAND_QOS)
        self._msg = Float64MultiArray()  # reused: publish() serialises it at once
        self._diagnostics = diagnostics
        self.sent = 0
        self.last: List[float] = []

    def subscribers(self) -> int:
        """Return how many subscriptions the command publisher is matched with."""
        return self._publisher.get_subscription_count()

    def wait_delivered(self, timeout: float) -> bool:
        """Wait up to ``timeout`` [s] until every reliable subscriber acknowledged the commands."""
        from rclpy.duration import Duration
        return self._publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))

    def publish(self, efforts: Sequence[float], model: RobotModel) -> List[float]:
        """Guard and publish; return what was sent."""
        safe, nonfinite, clamped = guard_efforts(efforts, joint_limits(model))
        if nonfinite:
            self._diagnostics.count('guard_nonfinite', nonfinite)
        if clamped:
            self._diagnostics.count('guard_clamped', clamped)
        self._msg.data = safe
        self._publisher.publish(self._msg)
        self.sent += 1
        self.last = safe
        return safe
