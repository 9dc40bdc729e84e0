"""
rosbag2 bags through ``rosbags``: the Jazzy types, a writer, a reader (ROS-free).

A bag is a DIRECTORY as ``ros2 bag record -s mcap`` makes it: ``metadata.yaml``
(``rosbag2_bagfile_information``, version :data:`ROSBAG2_VERSION`) and the
MCAP file, with rosbag2's metadata embedded unwrapped.  Writing is
``rosbags.rosbag2.Writer`` (:func:`open_writer`); the types, their
definitions and RIHS01 hashes are those of ROS 2 Jazzy (:data:`TYPESTORE`).
Reading is ``rosbags.highlevel.AnyReader`` (:func:`read_topics`): a bag
directory recorded by ``ros2 bag record`` (any storage rosbags reads) or a
single ``.mcap`` file.  :mod:`hip_reflex.eval.bag_recorder` records ROS
topics into a bag.
"""

from pathlib import Path
from typing import Iterator, Optional, Sequence, Tuple

from hip_reflex.errors import InvalidInput
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import get_typestore, Stores

__all__ = ['BagError', 'ROSBAG2_VERSION', 'TYPESTORE', 'open_writer', 'read_topics']

#: The rosbag2 bag format version of ROS 2 Jazzy.
ROSBAG2_VERSION = 9
#: The message types of ROS 2 Jazzy (definitions, CDR, RIHS01 hashes).
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class BagError(InvalidInput):
    """A bad bag path, topic or message type (the message names it)."""


def open_writer(path, *, compress: bool = True) -> Writer:
    """
    Create and open a new bag directory (MCAP storage, rosbag2 version 9).

    Parameters
    ----------
    path : str or Path
        The bag directory to create; it must not exist.
    compress : bool
        zstd-compress the MCAP chunks (rosbag2's ``storage`` compression
        mode: the file stays a plain ``.mcap``).

    Returns
    -------
    rosbags.rosbag2.Writer
        Open; add connections with ``typestore=TYPESTORE``, write CDR bytes,
        ``close()`` it (it writes ``metadata.yaml``).

    Raises
    ------
    BagError
        If ``path`` exists already.

    """
    try:
        writer = Writer(Path(path), version=ROSBAG2_VERSION, storage_plugin=StoragePlugin.MCAP)
        if compress:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
    except WriterError as exc:
        raise BagError(f'cannot create the bag {str(path)!r}: {exc}') from exc
    return writer


def read_topics(path, topics: Optional[Sequence[str]] = None
                ) -> Iterator[Tuple[str, int, object]]:
    """
    Yield ``(topic, log_time_ns, message)`` from a bag, in log time order.

    Parameters
    ----------
    path : str or Path
        A bag directory (``metadata.yaml`` and its storage files, as
        ``ros2 bag record`` writes it) or a single ``.mcap`` file.
    topics : sequence of str, optional
        Only these topics; default all.

    Yields
    ------
    tuple
        The topic, the receive time [ns] and the message decoded by rosbags
        with the definitions the bag carries (fields named as in ROS;
        numeric arrays are numpy arrays).

    Raises
    ------
    BagError
        If ``path`` does not exist or is not a bag rosbags reads.

    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'no bag at {str(path)!r}')
    if path.is_dir() and not (path / 'metadata.yaml').is_file():
        raise BagError(f'cannot read the bag {str(path)!r}: a directory without metadata.yaml')
    try:
        with AnyReader([path], default_typestore=TYPESTORE) as reader:
            wanted = [c for c in reader.connections
                      if topics is None or c.topic in topics]
            if not wanted:
                return  # (an empty selection would read every topic)
            for connection, log_ns, raw in reader.messages(connections=wanted):
                yield connection.topic, log_ns, reader.deserialize(raw, connection.msgtype)
    except AnyReaderError as exc:
        raise BagError(f'cannot read the bag {str(path)!r}: {exc}') from exc
