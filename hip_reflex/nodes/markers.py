"""
The ``markers`` topic: :mod:`hip_reflex.control.scene` as a ``visualization_msgs/MarkerArray``.

A timer of its own at ``markers.rate_hz`` (default 20 Hz; 0: no timer; a
change applies at once), never the control tick: each timer callback reads the latest
estimate, the Commander's last command and the classifier's last push, and
publishes one marker per shape (namespace = the shape's name, id 0; a shape
missing this time, e.g. the push arrow, is sent as ``DELETE``), only while
someone subscribes.  The header's ``frame_id`` is ``markers.frame_id``
(default ``world``: the simulator's world frame, in which its robot stands
with the foot at the origin; on a robot, the stance foot's frame); the stamp
is the estimate's (sensor time).  The topic name is relative
(``markers``), so it follows the node's namespace.
"""

from dataclasses import dataclass
from typing import Callable, Optional

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from hip_reflex.control.scene import scene, SHAPE_NAMES
from hip_reflex.nodes.conversions import stamp_to_msg
from hip_reflex.nodes.params import ValidatedParameters
from hip_reflex.param_spec import ParamSpec
from visualization_msgs.msg import Marker, MarkerArray

#: The marker parameters of ``reflex_node``.
MARKER_SPECS = (
    ParamSpec('markers.rate_hz', 20.0, 'Rate of the `markers` MarkerArray (links, CoM, '
              'capture point, push, primitive); its own timer, not the control tick; '
              '0: not published', 'Hz', 0.0, 100.0),
    ParamSpec('markers.frame_id', 'world', 'header.frame_id of the markers: the stance '
              "foot's frame (origin on the ground below the foot centre); `world` is the "
              "simulator's world frame, where its foot stands at the origin", '-'),
)
#: The topic, relative to the node's namespace.
TOPIC = 'markers'

_TYPES = {'lines': Marker.LINE_LIST, 'sphere': Marker.SPHERE, 'arrow': Marker.ARROW,
          'text': Marker.TEXT_VIEW_FACING}


def marker_of(shape, frame_id: str, stamp: float) -> Marker:
    """Return the ``Marker`` (action ADD) of one :class:`hip_reflex.control.scene.Shape`."""
    marker = Marker()
    marker.header.frame_id = frame_id
    marker.header.stamp = stamp_to_msg(stamp)
    marker.ns = shape.name
    marker.id = 0
    marker.type = _TYPES[shape.kind]
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.lifetime = Duration()  # until replaced
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = shape.colour
    size = float(shape.size)
    if shape.kind == 'sphere':
        x, y, z = shape.points[0]
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = x, y, z
        marker.scale.x = marker.scale.y = marker.scale.z = size
    elif shape.kind == 'text':
        x, y, z = shape.points[0]
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = x, y, z
        marker.scale.z = size
        marker.text = shape.text
    else:  # lines: width; arrow (two points): shaft diameter, head diameter, head length
        marker.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in shape.points]
        marker.scale.x = size
        if shape.kind == 'arrow':
            marker.scale.y, marker.scale.z = 2.0 * size, 3.0 * size
    return marker


def marker_array(shapes, frame_id: str, stamp: float) -> MarkerArray:
    """Return one marker per shape name: the shape's, or a DELETE if it is absent."""
    by_name = {shape.name: shape for shape in shapes}
    out = MarkerArray()
    for name in SHAPE_NAMES:
        shape = by_name.get(name)
        if shape is not None:
            out.markers.append(marker_of(shape, frame_id, stamp))
        else:
            marker = Marker()
            marker.header.frame_id = frame_id
            marker.header.stamp = stamp_to_msg(stamp)
            marker.ns, marker.id, marker.action = name, 0, Marker.DELETE
            out.markers.append(marker)
    return out


@dataclass(frozen=True)
class MarkerConfig:
    """The markers' settings: ``rate_hz`` [Hz] (0: off) and the header ``frame_id``."""

    rate_hz: float
    frame_id: str


def marker_config_from(values) -> MarkerConfig:
    """Build the :class:`MarkerConfig` from the values of :data:`MARKER_SPECS`."""
    return MarkerConfig(float(values['markers.rate_hz']), str(values['markers.frame_id']))


class MarkerPublisher:
    """
    Publish the scene on ``markers`` from a timer of ``node``.

    Parameters
    ----------
    node : rclpy.node.Node
        Owns the publisher and the timer; declares :data:`MARKER_SPECS`
        (validated like every reflex parameter; a change applies at once).
    config : callable
        Returns the current shared config (``model``, ``lipfm``).
    estimate, command, report : callable
        Return the latest estimate, the Commander's last command and the
        classifier's last push report (each may be None).

    """

    def __init__(self, node, config: Callable, estimate: Callable, command: Callable,
                 report: Callable):
        self._node = node
        self._sources = (config, estimate, command, report)
        self.published = 0
        self._publisher = self._timer = None
        self.config = None
        self.parameters = ValidatedParameters(node, MARKER_SPECS, marker_config_from,
                                              self._on_config)
        self._on_config(self.parameters.config)

    @property
    def rate_hz(self) -> float:
        """Return the markers' rate [Hz] (0: off)."""
        return self.config.rate_hz

    @property
    def frame_id(self) -> str:
        """Return the markers' header ``frame_id``."""
        return self.config.frame_id

    def _on_config(self, config: MarkerConfig) -> None:
        rate_changed = self.config is None or config.rate_hz != self.config.rate_hz
        self.config = config
        if not rate_changed:
            return
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        if config.rate_hz > 0.0:
            if self._publisher is None:
                self._publisher = self._node.create_publisher(MarkerArray, TOPIC, 10)
            self._timer = self._node.create_timer(1.0 / config.rate_hz, self.publish)

    def publish(self) -> Optional[MarkerArray]:
        """Publish the scene now (if anyone listens); return what was sent."""
        if self._timer is None or not self._publisher.get_subscription_count():
            return None
        config, estimate, command, report = (source() for source in self._sources)
        if estimate is not None:
            stamp = estimate.stamp
        else:
            stamp = max(0, self._node.get_clock().now().nanoseconds) * 1e-9
        try:
            shapes = scene(config.model, config.lipfm.omega, estimate, command, report)
        except ValueError as exc:  # e.g. a non-finite estimate: nothing to draw, never crash
            self._node.get_logger().warning(f'markers: {exc}', throttle_duration_sec=5.0)
            return None
        msg = marker_array(shapes, self.frame_id, stamp)
        self._publisher.publish(msg)
        self.published += 1
        return msg
