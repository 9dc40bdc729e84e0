"""
Tests of hip_reflex.eval.bag: bag directories written with rosbags, read back by AnyReader.

A bag the project writes is a rosbag2 directory as ``ros2 bag record -s mcap``
makes it: ``metadata.yaml`` (``rosbag2_bagfile_information``) next to the
``.mcap``, which embeds the same metadata unwrapped, as rosbag2's MCAP plugin
does.
"""

import struct

from hip_reflex.eval.bag import BagError, open_writer, read_topics, ROSBAG2_VERSION, TYPESTORE
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, \
    QosTime
import yaml

ARRAY = 'std_msgs/msg/Float64MultiArray'
FLAG = 'std_msgs/msg/Bool'
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


def _array(values):
    types = TYPESTORE.types
    return types[ARRAY](layout=types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
                        data=np.array(values, float))


@pytest.fixture
def written(tmp_path):
    """Write a small bag with the project's writer; return its path and what was sent."""
    path = tmp_path / 'run'
    sent = [(1_000 + 10 * k, [0.1 * k, -0.2 * k]) for k in range(5)]
    writer = open_writer(path)
    commands = writer.add_connection('/cmd', ARRAY, typestore=TYPESTORE)
    flag = writer.add_connection('/flag', FLAG, typestore=TYPESTORE,
                                 offered_qos_profiles=[LATCHED])
    for t, data in sent:
        writer.write(commands, t, TYPESTORE.serialize_cdr(_array(data), ARRAY))
    writer.write(flag, 1_025, TYPESTORE.serialize_cdr(TYPESTORE.types[FLAG](data=True), FLAG))
    writer.close()
    return path, sent


def test_the_bag_is_a_directory_with_a_valid_rosbag2_metadata_yaml(written):
    path, sent = written
    (storage,) = path.glob('*.mcap')
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == ROSBAG2_VERSION == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == [storage.name]
    assert info['starting_time'] == {'nanoseconds_since_epoch': sent[0][0]}
    assert info['duration'] == {'nanoseconds': sent[-1][0] - sent[0][0]}
    assert info['message_count'] == len(sent) + 1
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in topics.items()} == {'/cmd': 5, '/flag': 1}
    flag = topics['/flag']['topic_metadata']
    assert flag['type'] == FLAG and flag['serialization_format'] == 'cdr'
    assert flag['type_description_hash'] == TYPESTORE.hash_rihs01(FLAG)
    assert flag['type_description_hash'].startswith('RIHS01_')
    (offered,) = flag['offered_qos_profiles']
    assert offered['durability'] == 'transient_local' and offered['depth'] == 1
    # The .mcap embeds the same metadata unwrapped (as rosbag2's MCAP plugin writes it).
    data = storage.read_bytes()
    at = data.index(b'serialized_metadata') + len(b'serialized_metadata')
    (size,) = struct.unpack_from('<I', data, at)
    embedded = yaml.safe_load(data[at + 4:at + 4 + size].decode())
    assert 'rosbag2_bagfile_information' not in embedded
    assert embedded == info


def test_anyreader_gives_back_topics_types_counts_and_timestamps(written):
    path, sent = written
    with AnyReader([path]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {'/cmd': ARRAY, '/flag': FLAG}
        assert {c.topic: c.msgcount for c in reader.connections} == {'/cmd': 5, '/flag': 1}
        (flag,) = [c for c in reader.connections if c.topic == '/flag']
        assert flag.ext.offered_qos_profiles == [LATCHED]
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in
               reader.messages()]
    assert [(t, m.data.tolist()) for topic, t, m in got if topic == '/cmd'] == sent
    assert [(t, bool(m.data)) for topic, t, m in got if topic == '/flag'] == [(1_025, True)]


def test_read_topics_takes_the_directory_or_the_mcap_file_and_filters(written):
    path, sent = written
    (storage,) = path.glob('*.mcap')
    for source in (path, str(path), storage):
        got = [(t, m.data.tolist()) for _, t, m in read_topics(source, ['/cmd'])]
        assert got == sent, source
    everything = [(topic, t) for topic, t, _ in read_topics(path)]
    assert [t for _, t in everything] == sorted(t for _, t in everything)
    assert ('/flag', 1_025) in everything and len(everything) == 6
    assert list(read_topics(path, ['/not_recorded'])) == []


def test_bad_paths_are_refused_by_name(written, tmp_path):
    path, _ = written
    with pytest.raises(BagError, match='cannot create the bag .*run.*exists already'):
        open_writer(path)
    with pytest.raises(BagError, match='no bag at .*missing'):
        list(read_topics(tmp_path / 'missing'))
    (tmp_path / 'not_a_bag').mkdir()
    with pytest.raises(BagError, match='cannot read the bag .*not_a_bag'):
        list(read_topics(tmp_path / 'not_a_bag'))
