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

The ``.msg`` files are looked up under ``share/<pkg>/msg/`` of every prefix
in ``AMENT_PREFIX_PATH`` and of the running Python's prefix (the venv).
"""

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import re
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

__all__ = ['BagError', 'BagWriter', 'TopicQos', 'message_definition', 'type_hash',
           'normalize_type_name']

#: rosbag2's separator between the definitions of a schema.
DEFINITION_SEPARATOR = '=' * 80
#: Fields of a .msg whose type needs no definition of its own.
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
#: The rosbag2 bag format version written into the metadata (Jazzy).
ROSBAG2_VERSION = 9

_TYPE_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$')
_CONSTANT_RE = re.compile(r'^\S+\s+[A-Za-z][A-Za-z0-9_]*\s*=')


class BagError(ValueError):
    """A bad topic, type, message or time given to the bag writer (the message names it)."""


def normalize_type_name(type_name: str) -> str:
    """
    Return ``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type``.

    Raises
    ------
    BagError
        If ``type_name`` is not a message type name.

    """
    match = _TYPE_RE.match(type_name) if isinstance(type_name, str) else None
    if match is None:
        raise BagError(f'not a ROS message type name: {type_name!r} (expected pkg/msg/Type)')
    return f'{match.group(1)}/msg/{match.group(2)}'


def _share_dirs() -> List[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen, out = set(), []
    for prefix in prefixes:
        share = Path(prefix) / 'share'
        if share not in seen:
            seen.add(share)
            out.append(share)
    return out


def _interface_file(type_name: str, suffix: str) -> Optional[Path]:
    package, _, name = normalize_type_name(type_name).split('/')
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    return None


def _field_types(text: str, package: str) -> List[str]:
    """Return the complex types (``pkg/msg/Type``) used by the fields of a .msg text."""
    found = []
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        if _CONSTANT_RE.match(line):
            continue  # a constant: 'int8 NAME=1'
        type_token = line.split()[0]
        base = re.sub(r'\[.*\]$', '', type_token)
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVE_TYPES:
            continue
        if base == 'Header':
            found.append('std_msgs/msg/Header')
        elif '/' in base:
            found.append(normalize_type_name(base))
        else:
            found.append(f'{package}/msg/{base}')
    return found


def message_definition(type_name: str) -> str:
    """
    Return the ``ros2msg`` schema text of a message type with all its dependencies.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``).

    Returns
    -------
    str
        The type's ``.msg`` text, then for each dependency (depth first, once)
        a separator line, ``MSG: pkg/msg/Dep`` and its ``.msg`` text.

    Raises
    ------
    BagError
        If the ``.msg`` file of the type or of a dependency is not installed.

    """
    root = normalize_type_name(type_name)
    order: List[str] = []
    texts: Dict[str, str] = {}

    def visit(name: str) -> None:
        if name in texts:
            return
        path = _interface_file(name, '.msg')
        if path is None:
            raise BagError(f'no .msg definition of {name!r} under share/ of '
                           f'{[str(s) for s in _share_dirs()]}')
        texts[name] = path.read_text()
        order.append(name)
        for dep in _field_types(texts[name], name.split('/')[0]):
            visit(dep)

    visit(root)
    parts = [texts[root].rstrip('\n')]
    for name in order[1:]:
        parts.append(f'{DEFINITION_SEPARATOR}\nMSG: {name}\n{texts[name].rstrip()}')
    return '\n'.join(parts) + '\n'


def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash from the installed ``.json`` description ('' if none)."""
    name = normalize_type_name(type_name)
    path = _interface_file(name, '.json')
    if path is None:
        return ''
    try:
        hashes = json.loads(path.read_text()).get('type_hashes', [])
    except ValueError:
        return ''
    for entry in hashes:
        if entry.get('type_name') == name:
            return str(entry.get('hash_string', ''))
    return ''


@dataclass(frozen=True)
class TopicQos:
    """
    The QoS a topic's publisher offered, as rosbag2 stores it (``offered_qos_profiles``).

    Attributes
    ----------
    reliability : str
        ``'reliable'`` or ``'best_effort'``.
    durability : str
        ``'volatile'`` or ``'transient_local'``.
    history : str
        ``'keep_last'`` or ``'keep_all'``.
    depth : int
        History depth.

    """

    reliability: str = 'reliable'
    durability: str = 'volatile'
    history: str = 'keep_last'
    depth: int = 10

    def __post_init__(self):
        for name, allowed in (('reliability', ('reliable', 'best_effort')),
                              ('durability', ('volatile', 'transient_local')),
                              ('history', ('keep_last', 'keep_all'))):
            if getattr(self, name) not in allowed:
                raise BagError(f'TopicQos.{name} must be one of {allowed}, '
                               f'got {getattr(self, name)!r}')
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise BagError(f'TopicQos.depth must be an integer >= 0, got {self.depth!r}')

    def to_yaml(self) -> str:
        """Return the rosbag2 (version 9) YAML of a one-publisher profile list."""
        infinite = '    sec: 9223372036\n    nsec: 854775807\n'
        lines = [f'- history: {self.history}', f'  depth: {self.depth}',
                 f'  reliability: {self.reliability}', f'  durability: {self.durability}']
        for key in ('deadline', 'lifespan'):
            lines.append(f'  {key}:\n{infinite.rstrip()}')
        lines.append('  liveliness: automatic')
        lines.append(f'  liveliness_lease_duration:\n{infinite.rstrip()}')
        lines.append('  avoid_ros_namespace_conventions: false')
        return '\n'.join(lines) + '\n'


@dataclass
class _Topic:
    name: str
    type_name: str
    qos: TopicQos
    channel_id: int
    schema_id: int
    count: int = 0
    encoder: Any = None


@dataclass
class BagSummary:
    """What a finished bag holds: path, message count per topic, time span [ns]."""

    path: Path
    counts: Dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0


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
    def _metadata_yaml(self) -> str:
        start = self._start_ns or 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        total = sum(t.count for t in self._topics.values())
        empty = '""'
        lines = ['rosbag2_bagfile_information:', f'  version: {ROSBAG2_VERSION}',
                 '  storage_identifier: mcap', '  duration:',
                 f'    nanoseconds: {duration}', '  starting_time:',
                 f'    nanoseconds_since_epoch: {start}', f'  message_count: {total}',
                 '  topics_with_message_count:']
        for t in self._topics.values():
            qos = t.qos.to_yaml().replace('\n', '\n        ').rstrip()
            lines += ['    - topic_metadata:', f'        name: {t.name}',
                      f'        type: {t.type_name}', '        serialization_format: cdr',
                      f'        offered_qos_profiles:\n        {qos}',
                      f'        type_description_hash: {type_hash(t.type_name) or empty}',
                      f'      message_count: {t.count}']
        lines += ['  compression_format: ""', '  compression_mode: ""',
                  f'  relative_file_paths:\n    - {self.path.name}', '  files:',
                  f'    - path: {self.path.name}', '      starting_time:',
                  f'        nanoseconds_since_epoch: {start}', '      duration:',
                  f'        nanoseconds: {duration}', f'      message_count: {total}',
                  '  custom_data: ~', '  ros_distro: jazzy']
        return '\n'.join(lines) + '\n'

    def close(self) -> BagSummary:
        """Write the rosbag2 metadata record and the MCAP summary; return what was written."""
        if self._closed:
            return self._summary
        self._writer.add_metadata('rosbag2', {'serialized_metadata': self._metadata_yaml()})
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


def read_topics(path, topics: Optional[Sequence[str]] = None):
    """
    Yield ``(topic, log_time_ns, message)`` from a bag, decoded with ``mcap_ros2``.

    A convenience for tools and reports (the tests also read with ``rosbags``).
    """
    try:
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    except ImportError as exc:  # pragma: no cover - environment dependent
        raise ImportError('reading bags needs mcap-ros2-support: pip install '
                          'mcap-ros2-support') from exc
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            yield channel.topic, message.log_time, decoded
