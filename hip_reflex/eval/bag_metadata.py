"""
The rosbag2 metadata of an MCAP bag: offered QoS profiles, ``metadata.yaml``, what a bag holds.

rosbag2 stores each channel's publisher QoS as ``offered_qos_profiles``
(YAML, :meth:`TopicQos.to_yaml`) and the bag's ``metadata.yaml`` content
(:func:`metadata_yaml`, version :data:`ROSBAG2_VERSION`) in a Metadata
record ``'rosbag2'`` as ``serialized_metadata``.  :class:`BagSummary` is
what a finished bag holds.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, Optional

from hip_reflex.eval.bag_schema import BagError, type_hash

__all__ = ['BagSummary', 'ROSBAG2_VERSION', 'TopicQos', 'metadata_yaml']

#: The rosbag2 bag format version written into the metadata (Jazzy).
ROSBAG2_VERSION = 9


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
class BagSummary:
    """What a finished bag holds: path, message count per topic, time span [ns]."""

    path: Path
    counts: Dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0


def metadata_yaml(file_name: str, topics: Iterable, start_ns: Optional[int],
                  end_ns: Optional[int]) -> str:
    """
    Return a bag's ``metadata.yaml`` (``rosbag2_bagfile_information``).

    Parameters
    ----------
    file_name : str
        The ``.mcap`` file's name (the bag's one file).
    topics : iterable
        The topics, each with ``name``, ``type_name``, ``qos`` (a
        :class:`TopicQos`) and ``count`` (messages written).
    start_ns, end_ns : int or None
        The first and last log time [ns]; None: no message.

    """
    topics = list(topics)
    start = start_ns or 0
    duration = (end_ns - start) if end_ns is not None else 0
    total = sum(t.count for t in topics)
    empty = '""'
    lines = ['rosbag2_bagfile_information:', f'  version: {ROSBAG2_VERSION}',
             '  storage_identifier: mcap', '  duration:',
             f'    nanoseconds: {duration}', '  starting_time:',
             f'    nanoseconds_since_epoch: {start}', f'  message_count: {total}',
             '  topics_with_message_count:']
    for t in topics:
        qos = t.qos.to_yaml().replace('\n', '\n        ').rstrip()
        lines += ['    - topic_metadata:', f'        name: {t.name}',
                  f'        type: {t.type_name}', '        serialization_format: cdr',
                  f'        offered_qos_profiles:\n        {qos}',
                  f'        type_description_hash: {type_hash(t.type_name) or empty}',
                  f'      message_count: {t.count}']
    lines += ['  compression_format: ""', '  compression_mode: ""',
              f'  relative_file_paths:\n    - {file_name}', '  files:',
              f'    - path: {file_name}', '      starting_time:',
              f'        nanoseconds_since_epoch: {start}', '      duration:',
              f'        nanoseconds: {duration}', f'      message_count: {total}',
              '  custom_data: ~', '  ros_distro: jazzy']
    return '\n'.join(lines) + '\n'
