"""
Record ROS topics into a rosbag2 bag directory (:func:`hip_reflex.eval.bag.open_writer`).

A thin rclpy adapter, like ``ros2 bag record -s mcap``: one subscription per
topic with ``raw=True`` (the CDR bytes are stored untouched), a QoS adapted
to the topic's publishers (reliable and transient-local only if every
publisher offers it, so nothing is refused and latched messages are caught),
the publishers' offered QoS profiles in the bag, and the receive time from
the node's clock as the log time (simulation time when the node has
``use_sim_time``, as ``ros2 bag record --use-sim-time``).
"""

import importlib
import re
from typing import Dict, Iterable, List, Sequence, Tuple

from hip_reflex.eval.bag import BagError, open_writer, TYPESTORE
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)

#: Subscription depth: enough to absorb a burst at 1 kHz while the executor is busy.
RECORD_DEPTH = 1000

_TYPE_RE = re.compile(r'([A-Za-z][A-Za-z0-9_]*)/msg/([A-Za-z][A-Za-z0-9_]*)')


def message_class(type_name: str):
    """Return the rclpy message class of ``pkg/msg/Type``."""
    match = _TYPE_RE.fullmatch(type_name) if isinstance(type_name, str) else None
    if match is None:
        raise BagError(f'not a ROS message type name: {type_name!r} (expected pkg/msg/Type)')
    try:
        return getattr(importlib.import_module(f'{match.group(1)}.msg'), match.group(2))
    except (ImportError, AttributeError) as exc:
        raise BagError(f'message type {type_name!r} is not importable: {exc}') from exc


def type_name_of(msg_class) -> str:
    """Return ``pkg/msg/Type`` of an rclpy message class."""
    return f'{msg_class.__module__.split(".")[0]}/msg/{msg_class.__name__}'


def _qos_time(duration) -> QosTime:
    nanoseconds = int(duration.nanoseconds)
    return QosTime(nanoseconds // 10**9, nanoseconds % 10**9)


def bag_qos(profile: QoSProfile) -> Qos:
    """Return an rclpy QoS profile as rosbags stores it (``offered_qos_profiles``)."""
    # The rosbags enums carry the rmw values, as rclpy's policies do.
    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               _qos_time(profile.deadline), _qos_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)),
               _qos_time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def _subscription_qos(profiles: Sequence[QoSProfile]) -> QoSProfile:
    """Return a subscription QoS that matches every one of the publishers' ``profiles``."""
    reliable = not profiles or all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class BagRecorder:
    """
    Subscribe topics on ``node`` and write every message into a new bag directory.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the subscriptions (spin it on an executor).
    path : str or Path
        The bag directory to create (it must not exist); :meth:`close`
        finishes it.
    topics : iterable of (topic, type name) pairs, optional
        Topics to record now (more with :meth:`add`).

    """

    def __init__(self, node, path, topics: Iterable[Tuple[str, str]] = ()):
        self._node = node
        self._writer = open_writer(path)
        self.path = self._writer.path
        self._subscriptions: Dict[str, object] = {}
        self.recording = True
        self.counts: Dict[str, int] = {}
        try:
            for topic, type_name in topics:
                self.add(topic, type_name)
        except Exception:
            self.close()
            raise

    @property
    def topics(self) -> List[str]:
        """Return the recorded topics."""
        return list(self._subscriptions)

    def add(self, topic: str, type_name: str) -> bool:
        """
        Record ``topic`` (once); return False if it was already recorded.

        Raises
        ------
        BagError
            If the recorder is closed, or the type is not a ROS 2 Jazzy
            message type that rclpy and rosbags both know.

        """
        if not self.recording:
            raise BagError(f'the recorder of {str(self.path)!r} is closed')
        if topic in self._subscriptions:
            return False
        msg_class = message_class(type_name)
        if type_name not in TYPESTORE.fielddefs:
            raise BagError(f'{type_name!r} is not a ROS 2 Jazzy type of the rosbags typestore')
        profiles = [info.qos_profile for info in self._node.get_publishers_info_by_topic(topic)]
        subscription_qos = _subscription_qos(profiles)
        connection = self._writer.add_connection(
            topic, type_name, typestore=TYPESTORE,
            offered_qos_profiles=[bag_qos(p) for p in profiles or [subscription_qos]])
        self.counts[topic] = 0
        clock = self._node.get_clock()

        def on_message(data: bytes, topic=topic) -> None:
            if self.recording:
                self._writer.write(connection, max(0, clock.now().nanoseconds), data)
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

    def close(self) -> Dict[str, int]:
        """Stop recording, drop the subscriptions, finish the bag; return the counts per topic."""
        if self.recording:
            self.recording = False
            for subscription in self._subscriptions.values():
                self._node.destroy_subscription(subscription)
            self._subscriptions.clear()
            self._writer.close()
        return dict(self.counts)
