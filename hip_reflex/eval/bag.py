"""
A ROS-free writer of rosbag2-compatible MCAP files.

Written the way ``rosbag2_storage_mcap`` (ROS 2 Jazzy) writes a bag, so that
Foxglove, the ``mcap`` Python reader with ``mcap-ros2-support`` and
``rosbags`` all read it:

- MCAP header profile ``'ros2'``;
- one Schema per message type, named ``pkg/msg/Type``, encoding ``'ros2msg'``,
  whose data is the ``.msg`` text followed by every dependency's text, each
  after a line of 80 ``=`` and ``MSG: pkg/msg/Type`` (rosbag2's
  ``LocalMessageDefinitionSource`` format);
- one Channel per topic, message encoding ``'cdr'``, with the channel metadata
  ``offered_qos_profiles`` (YAML, as rosbag2 writes it) and ``topic_type_hash``
  (the RIHS01 hash of the type, read from the ``.json`` type description that
  ROS 2 Jazzy installs next to each ``.msg``);
- a Metadata record ``'rosbag2'`` with ``serialized_metadata``: the bag's
  ``metadata.yaml`` content (``rosbag2_bagfile_information``).

Messages are given either as CDR bytes (what an rclpy subscription with
``raw=True`` delivers: the recorder stores them untouched, like rosbag2) or
as objects/dicts encoded here with ``mcap_ros2``'s dynamic CDR encoder.

The schemas are made in :mod:`hip_reflex.eval.bag_schema`, the rosbag2
metadata in :mod:`hip_reflex.eval.bag_metadata`; :func:`read_topics`
(:mod:`hip_reflex.eval.bag_reader`) reads a bag back.  Their public names
are importable from here.
"""

from dataclasses import dataclass
from pathlib import Path
import re
import time
from typing import Any, Dict, Optional

from hip_reflex.eval.bag_metadata import BagSummary, metadata_yaml, ROSBAG2_VERSION, TopicQos
from hip_reflex.eval.bag_reader import read_topics
from hip_reflex.eval.bag_schema import (BagError, DEFINITION_SEPARATOR, message_definition,
                                        normalize_type_name, PRIMITIVE_TYPES, type_hash)

__all__ = ['BagError', 'BagWriter', 'TopicQos', 'message_definition', 'type_hash',
           'normalize_type_name', 'BagSummary', 'DEFINITION_SEPARATOR', 'PRIMITIVE_TYPES',
           'ROSBAG2_VERSION', 'read_topics']


@dataclass
class _Topic:
    name: str
    type_name: str
    qos: TopicQos
    channel_id: int
    schema_id: int
    count: int = 0
    encoder: Any = None


def _import_mcap():
    try:
        from mcap.writer import CompressionType, Writer
    except ImportError as exc:  # pragma: no cover - environment dependent
        raise ImportError('writing bags needs mcap: pip install mcap mcap-ros2-support') \
            from exc
    return CompressionType, Writer


class BagWriter:
    """
    Write one rosbag2-compatible MCAP file.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file to create (its directory is created).
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression.

    Examples
    --------
    >>> with BagWriter(tmp / 'run.mcap') as bag:            # doctest: +SKIP
    ...     bag.add_topic('/chatter', 'std_msgs/msg/String')
    ...     bag.write_message('/chatter', {'data': 'hi'}, log_time_ns=1)

    """

    def __init__(self, path, compression: str = 'zstd'):
        compression_type, writer_cls = _import_mcap()
        choices = {'zstd': compression_type.ZSTD, 'lz4': compression_type.LZ4,
                   'none': compression_type.NONE}
        if compression not in choices:
            raise BagError(f'compression must be one of {tuple(choices)}, got {compression!r}')
        self.path = Path(path)
        if self.path.suffix != '.mcap':
            raise BagError(f'bag path must end in .mcap, got {str(self.path)!r}')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, 'wb')
        self._writer = writer_cls(self._stream, compression=choices[compression])
        from hip_reflex import __name__ as package_name
        self._writer.start(profile='ros2', library=f'{package_name} bag (mcap)')
        self._schemas: Dict[str, int] = {}
        self._topics: Dict[str, _Topic] = {}
        self._start_ns: Optional[int] = None
        self._end_ns: Optional[int] = None
        self._closed = False
        self._created_ns = time.time_ns()

    # ------------------------------------------------------------------ topics
    def add_topic(self, topic: str, type_name: str, qos: Optional[TopicQos] = None) -> None:
        """
        Register a topic (a Channel, and its type's Schema once).

        Raises
        ------
        BagError
            If the topic name is malformed, already registered with another
            type, or the type's definition is not installed.

        """
        self._check_open()
        if not isinstance(topic, str) or not re.fullmatch(r'/[A-Za-z0-9_/~]*', topic):
            raise BagError(f'topic must be an absolute ROS name like /joint_states, '
                           f'got {topic!r}')
        name = normalize_type_name(type_name)
        known = self._topics.get(topic)
        if known is not None:
            if known.type_name != name:
                raise BagError(f'topic {topic!r} is registered as {known.type_name}, '
                               f'not {name}')
            return
        qos = TopicQos() if qos is None else qos
        if not isinstance(qos, TopicQos):
            raise BagError(f'qos must be a TopicQos, got {qos!r}')
        schema_id = self._schemas.get(name)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=name, encoding='ros2msg', data=message_definition(name).encode())
            self._schemas[name] = schema_id
        metadata = {'offered_qos_profiles': qos.to_yaml()}
        digest = type_hash(name)
        if digest:
            metadata['topic_type_hash'] = digest
        channel_id = self._writer.register_channel(topic=topic, message_encoding='cdr',
                                                   schema_id=schema_id, metadata=metadata)
        self._topics[topic] = _Topic(topic, name, qos, channel_id, schema_id)

    @property
    def topics(self) -> Dict[str, str]:
        """Return ``{topic: type}`` of the registered topics."""
        return {t.name: t.type_name for t in self._topics.values()}

    # ---------------------------------------------------------------- messages
    def write(self, topic: str, cdr: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        """
        Append a CDR-serialized message of a registered topic.

        Parameters
        ----------
        topic : str
            A topic registered with :meth:`add_topic`.
        cdr : bytes
            The serialized message (with its 4-byte CDR encapsulation header).
        log_time_ns : int
            Receive time [ns] (rosbag2's ``recv_timestamp``).
        publish_time_ns : int, optional
            Send time [ns]; default ``log_time_ns``.

        Raises
        ------
        BagError
            Unknown topic, empty data or a negative time.

        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f'topic {topic!r} is not registered; call add_topic first')
        if not isinstance(cdr, (bytes, bytearray, memoryview)) or len(cdr) < 4:
            raise BagError(f'{topic}: cdr must be serialized bytes (>= 4), got {type(cdr)}')
        log_time_ns = self._time('log_time_ns', log_time_ns)
        publish = log_time_ns if publish_time_ns is None \
            else self._time('publish_time_ns', publish_time_ns)
        self._writer.add_message(channel_id=entry.channel_id, log_time=log_time_ns,
                                 data=bytes(cdr), publish_time=publish, sequence=entry.count)
        entry.count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)

    def write_message(self, topic: str, message: Any, log_time_ns: int,
                      publish_time_ns: Optional[int] = None) -> None:
        """Encode ``message`` (an object or dict with the type's fields) to CDR and write it."""
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f'topic {topic!r} is not registered; call add_topic first')
        if entry.encoder is None:
            from mcap_ros2._dynamic import serialize_dynamic
            encoders = serialize_dynamic(entry.type_name, message_definition(entry.type_name))
            entry.encoder = encoders[entry.type_name]
        try:
            data = entry.encoder(message)
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise BagError(f'{topic}: cannot encode the message as {entry.type_name}: '
                           f'{exc}') from exc
        self.write(topic, data, log_time_ns, publish_time_ns)

    @staticmethod
    def _time(name: str, value) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise BagError(f'{name} must be an integer >= 0 [ns], got {value!r}')
        return value

    # ------------------------------------------------------------------- close
    def close(self) -> BagSummary:
        """Write the rosbag2 metadata record and the MCAP summary; return what was written."""
        if self._closed:
            return self._summary
        self._writer.add_metadata('rosbag2', {'serialized_metadata': metadata_yaml(
            self.path.name, self._topics.values(), self._start_ns, self._end_ns)})
        self._writer.finish()
        self._stream.close()
        self._closed = True
        self._summary = BagSummary(self.path, {t.name: t.count for t in self._topics.values()},
                                   self._start_ns or 0, self._end_ns or 0)
        return self._summary

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {str(self.path)!r} is closed')

    def __enter__(self) -> 'BagWriter':
        """Context manager entry."""
        return self

    def __exit__(self, *exc) -> None:
        """Close (finish the file) on exit."""
        self.close()
