"""push_perception.bag: rosbag2 MCAP and sqlite3 via rosbags."""

import numpy as np
from numpy.testing import assert_array_equal
from push_perception.bag import bag_topics, CloudBagWriter, read_messages, typestore
from push_perception.cloud import pack_xyz, xyz_from_cloud
import pytest


@pytest.mark.parametrize('storage,suffix', [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_write_read_roundtrip(tmp_path, storage, suffix):
    rng = np.random.default_rng(0)
    clouds = [rng.normal(size=(3, 4, 3)).astype(np.float32) for _ in range(3)]
    with CloudBagWriter(tmp_path / 'rec', '/camera/points', storage=storage) as w:
        for k, c in enumerate(clouds):
            w.write_cloud(pack_xyz(c), 'phoxi_camera', 10**9 + k)
    assert bag_topics(tmp_path / 'rec') == {'/camera/points': 'sensor_msgs/msg/PointCloud2'}
    store = typestore()
    msgs = list(read_messages(tmp_path / 'rec', '/camera/points'))
    assert [m.timestamp_ns for m in msgs] == [10**9, 10**9 + 1, 10**9 + 2]
    for m, c in zip(msgs, clouds):
        msg = store.deserialize_cdr(m.data, m.msgtype)
        assert msg.header.frame_id == 'phoxi_camera'
        assert_array_equal(xyz_from_cloud(msg), c)
    topic, stamp, raw, msgtype = msgs[0]
    assert (topic, stamp, msgtype) == ('/camera/points', 10**9, 'sensor_msgs/msg/PointCloud2')
    assert isinstance(raw, bytes)
    storage_file = next((tmp_path / 'rec').glob('*' + suffix))
    assert len(list(read_messages(storage_file))) == 3  # the storage file also works


def test_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match='expected a rosbag2 folder'):
        bag_topics(tmp_path / 'missing')
    with CloudBagWriter(tmp_path / 'rec') as w:
        w.write_cloud(pack_xyz(np.ones((1, 3))), 'f', 1)
    with pytest.raises(ValueError, match=r"expected topic '/other' in .*, got topics "
                                         r"\['/camera/points'\]"):
        list(read_messages(tmp_path / 'rec', '/other'))
    with pytest.raises(ValueError, match='expected storage mcap or sqlite3'):
        CloudBagWriter(tmp_path / 'x', storage='rosbag1')


def _recording(tmp_path, frames=3, storage='mcap'):
    rng = np.random.default_rng(1)
    with CloudBagWriter(tmp_path / 'rec', '/camera/points', storage=storage) as w:
        for k in range(frames):
            w.write_cloud(pack_xyz(rng.normal(size=(40, 50, 3)).astype(np.float32)),
                          'phoxi_camera_sensor', 10**9 + k)
    return tmp_path / 'rec'


def test_written_mcap_chunks_carry_crcs_and_a_corrupted_chunk_is_refused(tmp_path):
    import struct
    from push_perception.bag import BagError, write_mcap_chunk_crcs
    rec = _recording(tmp_path)
    mcap = next(rec.glob('*.mcap'))
    assert write_mcap_chunk_crcs(mcap) == 0  # the writer filled them all in already
    data = bytearray(mcap.read_bytes())
    chunk = data.index(b'\x06', 8)  # the first record after the header is the chunk
    assert struct.unpack_from('<I', data, chunk + 9 + 24)[0] != 0
    assert len(list(read_messages(rec))) == 3
    start = chunk + 200
    data[start:start + 4096] = bytes(4096)  # 4 KB of zeros inside the chunk
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r'cannot read recording .*rec: Chunk checksum '
                                       r'mismatch. \(ReaderError\)$'):
        list(read_messages(rec))


def test_a_lone_storage_file_is_a_recording(tmp_path):
    rec = _recording(tmp_path)
    lone = tmp_path / 'lone'
    lone.mkdir()
    mcap = next(rec.glob('*.mcap'))
    mcap.rename(lone / 'only.mcap')
    assert bag_topics(lone / 'only.mcap') == {'/camera/points': 'sensor_msgs/msg/PointCloud2'}
    assert len(list(read_messages(lone / 'only.mcap'))) == 3
    assert len(list(read_messages(lone))) == 3  # a folder with one storage file, no yaml


@pytest.mark.parametrize('damage', ['truncate', 'garbage', 'empty', 'bad_yaml'])
def test_unreadable_recordings_are_one_line_bag_errors(tmp_path, damage):
    from push_perception.bag import BagError
    rec = _recording(tmp_path)
    mcap = next(rec.glob('*.mcap'))
    data = mcap.read_bytes()
    if damage == 'truncate':
        mcap.write_bytes(data[:len(data) // 2])
    elif damage == 'garbage':
        mcap.write_bytes(b'not a bag at all' * 100)
    elif damage == 'empty':
        mcap.write_bytes(b'')
    else:
        (rec / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    with pytest.raises(BagError) as info:
        bag_topics(rec)
    text = str(info.value)
    assert text.startswith(f'cannot read recording {rec}') and '\n' not in text


def test_truncated_sqlite3_is_a_bag_error(tmp_path):
    from push_perception.bag import BagError
    rec = _recording(tmp_path, storage='sqlite3')
    db = next(rec.glob('*.db3'))
    db.write_bytes(db.read_bytes()[:1000])
    with pytest.raises(BagError, match='cannot read recording'):
        list(read_messages(rec))
