"""
One diagnostic status per reflex node on ``/diagnostics``.

Levels (diagnostic_msgs/DiagnosticStatus): OK, WARN (small capture margin),
ERROR (unrecoverable push: a step is required), STALE (sensors silent).  The
status is published periodically on the steady clock (so it keeps coming when
a simulated clock stops) and at once whenever the level changes.  Key values
are strings, as the message requires; counters (rejected samples, clamped
commands, malformed messages) only ever grow.
"""

from collections import Counter
import math
from typing import Dict

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


def _format(value) -> str:
    if isinstance(value, float):
        return f'{value:.6g}' if math.isfinite(value) else str(value)
    return str(value)


class DiagnosticsReporter:
    """
    Keep and publish a node's :class:`DiagnosticStatus`.

    Parameters
    ----------
    node : rclpy.node.Node
        Owner; the status is named ``'<node name>: push-recovery reflex'``.
    period : float
        Publishing period on the steady clock [s].

    """

    def __init__(self, node, period: float = 0.5):
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.level = OK
        self.message = 'starting'
        self.values: Dict[str, str] = {}
        self.counters: Counter = Counter()
        self._timer = node.create_timer(period, self.publish,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def set_level(self, level: int, message: str) -> None:
        """Set the level and message; publish at once if the level changed."""
        changed = level != self.level
        self.level, self.message = level, message
        if changed:
            self.publish()

    def update(self, **values) -> None:
        """Set key values (numbers are formatted with 6 significant digits)."""
        for key, value in values.items():
            self.values[key] = _format(value)

    def count(self, key: str, amount: int = 1) -> None:
        """Add to a counter reported as a key value."""
        self.counters[key] += amount

    def status(self) -> DiagnosticStatus:
        """Return the current status message."""
        values = dict(self.values)
        values.update({k: str(v) for k, v in sorted(self.counters.items())})
        return DiagnosticStatus(
            level=self.level, name=f'{self._node.get_name()}: push-recovery reflex',
            message=self.message, hardware_id='hip_reflex',
            values=[KeyValue(key=k, value=v) for k, v in values.items()])

    def publish(self) -> None:
        """Publish the status now."""
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        array.status = [self.status()]
        self._publisher.publish(array)
