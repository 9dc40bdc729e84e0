"""Tests of hip_reflex.eval.bag: rosbag2-compatible MCAP, read back by mcap_ros2 AND rosbags."""

from pathlib import Path

from hip_reflex.eval.bag import (BagError, BagWriter, message_definition, normalize_type_name,
                                 read_topics, TopicQos, type_hash)
import pytest
import yaml


def _rosbags_messages(path: Path):
    from rosbags.highlevel import AnyReader
    out = []
    with AnyReader([path]) as reader:
        for connection, stamp, raw in reader.messages():
            out.append((connection.topic, stamp, reader.deserialize(raw, connection.msgtype)))
    return out


def test_type_names_normalised_and_refused():
    assert normalize_type_name('sensor_msgs/JointState') == 'sensor_msgs/msg/JointState'
    assert normalize_type_name('std_msgs/msg/Bool') == 'std_msgs/msg/Bool'
    with pytest.raises(BagError, match='not a ROS message type name'):
        normalize_type_name('JointState')


def test_definition_lists_each_dependency_once_after_the_type():
    text = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    blocks = text.split('=' * 80 + '\n')
    names = [b.split('\n', 1)[0] for b in blocks[1:]]
    assert names == ['MSG: std_msgs/msg/Header', 'MSG: builtin_interfaces/msg/Time',
                     'MSG: diagnostic_msgs/msg/DiagnosticStatus',
                     'MSG: diagnostic_msgs/msg/KeyValue']
    assert 'DiagnosticStatus[] status' in blocks[0]
    # The constants of DiagnosticStatus are not taken for field types.
    assert 'byte OK=0' in text


def test_type_hash_agrees_with_rosbags_own_rihs01_of_our_definition():
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    for name in ('sensor_msgs/msg/JointState', 'nav_msgs/msg/Odometry',
                 'trajectory_msgs/msg/JointTrajectory'):
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(message_definition(name), name))
        assert type_hash(name).startswith('RIHS01_')
        assert store.hash_rihs01(name) == type_hash(name)


def test_writer_refuses_bad_input(tmp_path):
    with pytest.raises(BagError, match='must end in .mcap'):
        BagWriter(tmp_path / 'x.bag')
    with pytest.raises(BagError, match='compression must be one of'):
        BagWriter(tmp_path / 'x.mcap', compression='gzip')
    with BagWriter(tmp_path / 'x.mcap') as bag:
        with pytest.raises(BagError, match='absolute ROS name'):
            bag.add_topic('chatter', 'std_msgs/msg/String')
        bag.add_topic('/chatter', 'std_msgs/msg/String')
        with pytest.raises(BagError, match='registered as std_msgs/msg/String'):
            bag.add_topic('/chatter', 'std_msgs/msg/Bool')
        with pytest.raises(BagError, match="no .msg definition of 'std_msgs/msg/Nope'"):
            bag.add_topic('/nope', 'std_msgs/msg/Nope')
        with pytest.raises(BagError, match="'/other' is not registered"):
            bag.write('/other', b'\x00\x01\x00\x00', 1)
        with pytest.raises(BagError, match='log_time_ns must be an integer >= 0'):
            bag.write_message('/chatter', {'data': 'x'}, -1)
        bag.add_topic('/array', 'std_msgs/msg/Float64MultiArray')
        with pytest.raises(BagError, match='cannot encode the message as std_msgs/msg/Float64'):
            bag.write_message('/array', {'data': 'abc'}, 1)
    with pytest.raises(BagError, match='is closed'):
        bag.add_topic('/late', 'std_msgs/msg/String')
    with pytest.raises(BagError, match='TopicQos.reliability'):
        TopicQos(reliability='sometimes')


def test_ros_free_messages_round_trip_through_both_readers(tmp_path):
    path = tmp_path / 'free.mcap'
    sent = [(10 + k, [0.1 * k, -0.2 * k]) for k in range(5)]
    with BagWriter(path) as bag:
        bag.add_topic('/cmd', 'std_msgs/msg/Float64MultiArray',
                      TopicQos(reliability='best_effort', depth=3))
        for t, data in sent:
            bag.write_message('/cmd', {'layout': {'dim': [], 'data_offset': 0},
                                       'data': data}, t)
    summary = bag.close()
    assert summary.counts == {'/cmd': 5} and (summary.start_ns, summary.end_ns) == (10, 14)
    by_mcap = [(t, list(m.data)) for _, t, m in read_topics(path)]
    by_rosbags = [(t, m.data.tolist()) for _, t, m in _rosbags_messages(path)]
    assert by_mcap == sent == by_rosbags


def test_rosbag2_conventions_in_the_file(tmp_path):
    from mcap.reader import make_reader
    path = tmp_path / 'conv.mcap'
    with BagWriter(path) as bag:
        bag.add_topic('/flag', 'std_msgs/msg/Bool', TopicQos(durability='transient_local'))
        bag.write_message('/flag', {'data': True}, 5)
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        (schema,) = summary.schemas.values()
        (channel,) = summary.channels.values()
        assert (schema.name, schema.encoding) == ('std_msgs/msg/Bool', 'ros2msg')
        assert channel.message_encoding == 'cdr'
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert qos[0]['durability'] == 'transient_local' and qos[0]['depth'] == 10
        assert channel.metadata['topic_type_hash'] == type_hash('std_msgs/msg/Bool')
        (record,) = list(reader.iter_metadata())
    assert record.name == 'rosbag2'
    info = yaml.safe_load(record.metadata['serialized_metadata'])['rosbag2_bagfile_information']
    assert info['storage_identifier'] == 'mcap' and info['message_count'] == 1
    (topic,) = info['topics_with_message_count']
    assert topic['topic_metadata']['name'] == '/flag' and topic['message_count'] == 1
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        (connection,) = reader.connections
        assert connection.ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'
