"""rosbag2 recordings (MCAP or sqlite3) read and written with ``rosbags`` (no rclpy).

Messages stay raw CDR bytes: the replay node deserialises them with
``rclpy.serialization.deserialize_message`` (C speed), the recorder serialises
with the rosbags Jazzy typestore.

A recording is a rosbag2 folder (metadata.yaml + .mcap or .db3) or a storage file
alone (a .mcap or .db3 without metadata.yaml, or a folder holding exactly one).
Every failure to read one (missing, truncated, corrupted, not a recording) is a
:class:`BagError` with one line naming the file and the problem. MCAP chunk CRCs are
checked where the file carries them (rosbags checks a non-zero chunk CRC when it
reads the chunk; its writer writes 0, so :class:`CloudBagWriter` fills them in).
"""

from binascii import crc32
from pathlib import Path
import struct
from typing import Any, Iterator, NamedTuple

import numpy as np
from push_perception.cloud import RawCloud
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

POINTCLOUD2 = 'sensor_msgs/msg/PointCloud2'
MCAP_MAGIC = b'\x89MCAP0\r\n'
STORAGE_SUFFIXES = ('.mcap', '.db3')


class BagError(ValueError):
    """A recording that cannot be read; ``str()`` is one line naming file and problem."""


class BagMessage(NamedTuple):
    """One recorded message: topic, receive time (ns), raw CDR bytes, type name.

    A tuple, so ``for topic, timestamp_ns, data, msgtype in read_messages(path)`` works.
    """

    topic: str
    timestamp_ns: int
    data: bytes
    msgtype: str


def typestore() -> Any:
    """The rosbags typestore of ROS 2 Jazzy."""
    return get_typestore(Stores.ROS2_JAZZY)


def bag_topics(path: str | Path) -> dict[str, str]:
    """Topics of a rosbag2 folder (or its .mcap/.db3 file) and their message types.

    Raises
    ------
    FileNotFoundError
        No rosbag2 recording at ``path``.
    BagError
        The recording cannot be opened (truncated, corrupted, not a recording).
    """
    source = _bag_source(path)
    try:
        with Reader(source) as reader:
            return {c.topic: c.msgtype for c in reader.connections}
    except Exception as err:  # rosbags raises ReaderError, OSError, yaml and struct errors
        raise _bag_error(source, err) from None


def read_messages(path: str | Path, topic: str | None = None) -> Iterator[BagMessage]:
    """Yield the messages of a rosbag2 recording in timestamp order.

    Parameters
    ----------
    path : str or Path
        The recording folder (metadata.yaml + .mcap or .db3), or the storage file.
    topic : str or None
        Only this topic; None yields all.

    Raises
    ------
    FileNotFoundError
        No recording at ``path``.
    ValueError
        ``topic`` is not in the recording (the message lists the topics there).
    BagError
        The recording cannot be read (truncated, corrupted: chunk CRC mismatch, ...);
        raised when the reader reaches the bad part.
    """
    source = _bag_source(path)
    try:
        with Reader(source) as reader:
            conns = list(reader.connections)
            if topic is not None:
                conns = [c for c in conns if c.topic == topic]
                if not conns:
                    topics = sorted({c.topic for c in reader.connections})
                    raise BagError(f'expected topic {topic!r} in {path}, got topics '
                                   f'{topics}')
            for conn, timestamp, raw in reader.messages(connections=conns):
                yield BagMessage(conn.topic, int(timestamp), bytes(raw), conn.msgtype)
    except BagError:
        raise
    except Exception as err:  # rosbags raises ReaderError, OSError, sqlite3, struct errors
        raise _bag_error(source, err) from None


def _bag_source(path: str | Path) -> Path:
    """The folder or storage file rosbags should open for ``path``."""
    p = Path(path)
    if p.is_file() and p.suffix in STORAGE_SUFFIXES:
        return p  # a storage file alone (rosbags reads its own summary)
    if p.is_dir():
        if (p / 'metadata.yaml').is_file():
            return p
        files = [f for f in sorted(p.iterdir()) if f.suffix in STORAGE_SUFFIXES]
        if len(files) == 1:
            return files[0]
    raise FileNotFoundError(f'expected a rosbag2 folder (metadata.yaml + .mcap or .db3) or a '
                            f'.mcap or .db3 storage file, got {path}')


def _bag_error(source: Path, err: Exception) -> BagError:
    text = ' '.join(str(err).split()) or type(err).__name__
    return BagError(f'cannot read recording {source}: {text} ({type(err).__name__})')


def write_mcap_chunk_crcs(path: str | Path) -> int:
    """Fill in the CRC32 of every uncompressed MCAP chunk that has none; returns how many.

    The MCAP chunk record: opcode 0x06, u64 length, then message start and end time
    (u64), uncompressed size (u64), uncompressed CRC32 (u32, 0 = none), compression
    (u32-prefixed string), records (u64-prefixed bytes). Compressed chunks are left as
    they are.
    """
    count = 0
    with open(path, 'r+b') as f:
        if f.read(8) != MCAP_MAGIC:
            raise BagError(f'cannot read recording {path}: not an MCAP file (bad magic)')
        pos = 8
        while True:
            f.seek(pos)
            head = f.read(9)
            if len(head) < 9:
                break
            op, length = struct.unpack('<BQ', head)
            if op == 0x0F:  # DataEnd: the summary follows
                break
            if op == 0x06:
                body = f.read(length)
                crc, = struct.unpack_from('<I', body, 24)
                n_comp, = struct.unpack_from('<I', body, 28)
                compression = body[32:32 + n_comp]
                data = body[32 + n_comp + 8:]
                if crc == 0 and compression == b'':
                    f.seek(pos + 9 + 24)
                    f.write(struct.pack('<I', crc32(data)))
                    count += 1
            pos += 9 + length
    return count


class CloudBagWriter:
    """Write PointCloud2 messages into a new rosbag2 recording.

    Parameters
    ----------
    path : str or Path
        Folder to create (must not exist).
    topic : str
    storage : {'mcap', 'sqlite3'}

    Examples
    --------
    >>> with CloudBagWriter(tmp / 'rec', '/camera/points') as w:  # doctest: +SKIP
    ...     w.write_cloud(raw_cloud, 'phoxi_camera', stamp_ns)
    """

    def __init__(self, path: str | Path, topic: str = '/camera/points',
                 storage: str = 'mcap') -> None:
        plugins = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
        if storage not in plugins:
            raise ValueError(f'expected storage mcap or sqlite3, got {storage!r}')
        self._store = typestore()
        self._path = Path(path)
        self._writer = Writer(self._path, version=9, storage_plugin=plugins[storage])
        self._topic = topic
        self._conn = None

    def __enter__(self) -> 'CloudBagWriter':
        self._writer.open()
        self._conn = self._writer.add_connection(self._topic, POINTCLOUD2,
                                                 typestore=self._store)
        return self

    def __exit__(self, *exc: object) -> None:
        self._writer.close()
        for storage in Path(self._path).glob('*.mcap'):
            write_mcap_chunk_crcs(storage)  # rosbags writes 0: no check possible

    def write_cloud(self, raw: RawCloud, frame_id: str, stamp_ns: int) -> None:
        """Append one cloud, stamped (header and bag time) with ``stamp_ns``."""
        t = self._store.types
        msg = t[POINTCLOUD2](
            header=t['std_msgs/msg/Header'](
                stamp=t['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 10**9),
                                                       nanosec=int(stamp_ns % 10**9)),
                frame_id=frame_id),
            height=raw.height, width=raw.width,
            fields=[t['sensor_msgs/msg/PointField'](name=f.name, offset=f.offset,
                                                    datatype=f.datatype, count=f.count)
                    for f in raw.fields],
            is_bigendian=raw.is_bigendian, point_step=raw.point_step,
            row_step=raw.row_step, data=np.frombuffer(raw.data, dtype=np.uint8),
            is_dense=raw.is_dense)
        self._writer.write(self._conn, int(stamp_ns),
                           self._store.serialize_cdr(msg, POINTCLOUD2))
