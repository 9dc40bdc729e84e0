"""
Record ROS topics into a rosbag2-compatible MCAP file (:mod:`hip_reflex.eval.bag`).

A thin rclpy adapter, like ``ros2 bag record``: one subscription per topic
with ``raw=True`` (the CDR bytes are stored untouched), a QoS adapted to the
topic's publishers (reliable and transient-local only if every publisher
offers it, so nothing is refused and latched messages are caught), and the
receive time from the node's clock as the log time (simulation time when the
node has ``use_sim_time``, as ``ros2 bag record --use-sim-time``).
"""

import importlib
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from hip_reflex.eval.bag import BagError, BagWriter, normalize_type_name, TopicQos
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Subscription depth: enough to absorb a burst at 1 kHz while the executor is busy.
RECORD_DEPTH = 1000


def message_class(type_name: str):
    """Return the rclpy message class of ``pkg/msg/Type``."""
    package, _, name = normalize_type_name(type_name).split('/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f'message type {type_name!r} is not importable: {exc}') from exc


def type_name_of(msg_class) -> str:
    """Return ``pkg/msg/Type`` of an rclpy message class."""
    return f'{msg_class.__module__.split(".")[0]}/msg/{msg_class.__name__}'


def _offered_qos(node, topic: str) -> Tuple[QoSProfile, TopicQos]:
    """Return a subscription QoS matching every publisher of ``topic``, and what they offer."""
    infos = node.get_publishers_info_by_topic(topic)
    profiles = [info.qos_profile for info in infos]
    reliable = bool(profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    if not profiles:
        reliable = True  # nobody publishes yet: a reliable request matches reliable writers
    subscription = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    first = profiles[0] if profiles else subscription
    offered = TopicQos(
        reliability='reliable' if first.reliability == ReliabilityPolicy.RELIABLE
        else 'best_effort',
        durability='transient_local' if first.durability == DurabilityPolicy.TRANSIENT_LOCAL
        else 'volatile',
        history='keep_all' if first.history == HistoryPolicy.KEEP_ALL else 'keep_last',
        depth=int(first.depth))
    return subscription, offered


class BagRecorder:
    """
    Subscribe topics on ``node`` and write every message into ``writer``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the subscriptions (spin it on an executor).
    writer : BagWriter
        Where the messages go; :meth:`close` closes it.
    topics : iterable of (topic, type name) pairs, optional
        Topics to record now (more with :meth:`add`).

    """

    def __init__(self, node, writer: BagWriter, topics: Iterable[Tuple[str, str]] = ()):
        if not isinstance(writer, BagWriter):
            raise BagError(f'writer must be a BagWriter, got {writer!r}')
        self._node = node
        self._writer = writer
        self._subscriptions: Dict[str, object] = {}
        self.recording = True
        self.counts: Dict[str, int] = {}
        for topic, type_name in topics:
            self.add(topic, type_name)

    @property
    def topics(self) -> List[str]:
        """Return the recorded topics."""
        return list(self._subscriptions)

    def add(self, topic: str, type_name: str) -> bool:
        """Record ``topic`` (once); return False if it was already recorded."""
        if topic in self._subscriptions:
            return False
        msg_class = message_class(type_name)
        subscription_qos, offered = _offered_qos(self._node, topic)
        self._writer.add_topic(topic, type_name, offered)
        self.counts[topic] = 0
        clock = self._node.get_clock()

        def on_message(data: bytes, topic=topic) -> None:
            if self.recording:
                self._writer.write(topic, data, max(0, clock.now().nanoseconds))
                self.counts[topic] += 1

        self._subscriptions[topic] = self._node.create_subscription(
            msg_class, topic, on_message, subscription_qos, raw=True)
        return True

    def add_discovered(self, prefixes: Sequence[str] = ('/',),
                       exclude: Sequence[str] = ('/rosout', '/parameter_events')) -> List[str]:
        """Record every topic now in the graph whose name starts with one of ``prefixes``."""
        added = []
        for topic, types in self._node.get_topic_names_and_types():
            if topic in exclude or not any(topic.startswith(p) for p in prefixes):
                continue
            if len(types) == 1 and self.add(topic, types[0]):
                added.append(topic)
        return added

    def close(self) -> Optional[object]:
        """Stop recording, drop the subscriptions and close the bag; return its summary."""
        self.recording = False
        for subscription in self._subscriptions.values():
            self._node.destroy_subscription(subscription)
        self._subscriptions.clear()
        return self._writer.close()
