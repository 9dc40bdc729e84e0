"""
Reading a rosbag2 MCAP file back: its messages decoded with ``mcap_ros2``.

A convenience for tools and reports (:func:`read_topics`); the tests also
read the bags with ``rosbags``.
"""

from typing import Optional, Sequence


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
