"""push_perception.cloud: PointCloud2 bytes <-> numpy."""

from dataclasses import replace

import numpy as np
from numpy.testing import assert_array_equal
from push_perception import cloud
from push_perception.cloud import Field, pack_fields, pack_xyz, RawCloud, xyz_from_cloud
import pytest


def _grid(rng, h=4, w=5):
    return rng.normal(size=(h, w, 3)).astype(np.float32)


def _columns(xyz, **extra):
    cols = {'x': xyz[..., 0], 'y': xyz[..., 1], 'z': xyz[..., 2]}
    cols.update(extra)
    return cols


@pytest.mark.parametrize('bigendian', [False, True])
def test_roundtrip_organised_and_unorganised(bigendian):
    xyz = _grid(np.random.default_rng(0))
    raw = pack_xyz(xyz, is_bigendian=bigendian)
    assert (raw.height, raw.width, raw.point_step, raw.row_step) == (4, 5, 12, 60)
    assert_array_equal(xyz_from_cloud(raw), xyz)
    assert_array_equal(xyz_from_cloud(raw, organised=False), xyz.reshape(-1, 3))
    flat = pack_xyz(xyz.reshape(-1, 3))
    assert flat.height == 1
    assert xyz_from_cloud(flat).shape == (20, 3)
    assert_array_equal(xyz_from_cloud(flat, organised=True)[0], xyz.reshape(-1, 3))


def test_big_endian_bytes_differ_and_parse_the_same():
    xyz = _grid(np.random.default_rng(1))
    little, big = pack_xyz(xyz), pack_xyz(xyz, is_bigendian=True)
    assert little.data != big.data
    assert big.data[:4] == np.array([xyz[0, 0, 0]], dtype='>f4').tobytes()
    assert_array_equal(xyz_from_cloud(big), xyz_from_cloud(little))


def test_point_step_and_row_step_padding_and_field_order():
    rng = np.random.default_rng(2)
    xyz = _grid(rng, 3, 7)
    # z first, x last, 9 bytes of point padding, 13 bytes of row padding.
    raw = pack_fields({'z': xyz[..., 2], 'y': xyz[..., 1], 'x': xyz[..., 0]},
                      offsets={'z': 0, 'y': 8, 'x': 16}, point_step=29,
                      row_step=7 * 29 + 13)
    assert len(raw.data) == 3 * (7 * 29 + 13)
    assert_array_equal(xyz_from_cloud(raw), xyz)


def test_phoxi_extra_fields_are_ignored():
    rng = np.random.default_rng(3)
    xyz = _grid(rng, 6, 8)
    extra = {'rgb': rng.integers(0, 2**24, (6, 8)).astype(np.uint32),
             'normal_x': rng.normal(size=(6, 8)).astype(np.float32),
             'normal_y': rng.normal(size=(6, 8)).astype(np.float32),
             'normal_z': rng.normal(size=(6, 8)).astype(np.float32),
             'confidence': rng.random((6, 8)).astype(np.float32),
             'intensity': rng.random((6, 8)).astype(np.float64)}
    for bigendian in (False, True):
        raw = pack_fields(_columns(xyz, **extra), point_step=48, is_bigendian=bigendian)
        assert_array_equal(xyz_from_cloud(raw), xyz)


def test_invalid_points_nan_and_zero():
    xyz = np.array([[1, 2, 3], [np.nan, 0, 1], [0, 0, 0], [0, 0, 1e-3], [np.inf, 1, 1],
                    [0, np.nan, np.nan]], dtype=np.float32)
    assert_array_equal(cloud.valid_mask(xyz), [True, False, False, True, False, False])
    raw = pack_xyz(xyz)
    assert not raw.is_dense
    assert_array_equal(cloud.valid_points(xyz_from_cloud(raw)), xyz[[0, 3]])
    organised = xyz.reshape(2, 3, 3)
    assert cloud.valid_mask(organised).shape == (2, 3)
    assert cloud.valid_points(organised).shape == (2, 3)


def test_empty_cloud_and_one_point():
    empty = RawCloud(fields=(), data=b'', width=0, height=0, point_step=0, row_step=0)
    assert xyz_from_cloud(empty).shape == (0, 3)
    assert xyz_from_cloud(replace(empty, height=1)).shape == (0, 3)
    one = pack_xyz([[0.1, 0.2, 0.3]])
    assert_array_equal(xyz_from_cloud(one), np.float32([[0.1, 0.2, 0.3]]))
    assert pack_xyz(np.zeros((0, 3))).width == 0


def test_missing_field():
    xyz = _grid(np.random.default_rng(4))
    raw = pack_fields({'x': xyz[..., 0], 'y': xyz[..., 1], 'rgb': xyz[..., 2]})
    with pytest.raises(ValueError, match=r"expected fields x, y, z, .*missing \['z'\]"):
        xyz_from_cloud(raw)


@pytest.mark.parametrize('dtype,name', [(np.float64, 'FLOAT64'), (np.int16, 'INT16'),
                                        (np.uint32, 'UINT32')])
def test_non_float32_xyz_rejected(dtype, name):
    xyz = _grid(np.random.default_rng(5)).astype(dtype)
    raw = pack_fields(_columns(xyz))
    with pytest.raises(ValueError, match=f"expected FLOAT32 .* for field 'x', got {name}"):
        xyz_from_cloud(raw)


def test_unknown_datatype_and_count():
    raw = pack_xyz(_grid(np.random.default_rng(6)))
    bad = replace(raw, fields=(Field('x', 0, 42), *raw.fields[1:]))
    with pytest.raises(ValueError, match='got unknown datatype 42'):
        xyz_from_cloud(bad)
    bad = replace(raw, fields=(*raw.fields[:2], Field('z', 8, cloud.FLOAT32, 3)))
    with pytest.raises(ValueError, match="expected count 1 for field 'z', got 3"):
        xyz_from_cloud(bad)


def test_repeated_overlapping_or_too_many_fields_are_refused():
    raw = pack_xyz(_grid(np.random.default_rng(16)))
    same = replace(raw, fields=tuple(Field(n, 0, cloud.FLOAT32, 1) for n in 'xyz'))
    with pytest.raises(ValueError, match=r'x, y, z in separate 4-byte ranges, got offsets '
                                         r'\[0, 0, 0\]'):
        xyz_from_cloud(same)
    twice = replace(raw, fields=(*raw.fields, Field('x', 0, cloud.FLOAT32, 1)))
    with pytest.raises(ValueError, match=r"each of x, y, z once, got \['x'\]"):
        xyz_from_cloud(twice)
    many = replace(raw, fields=(*raw.fields, *(Field(f'f{i}', 0, cloud.FLOAT32, 1)
                                               for i in range(cloud.MAX_FIELDS))))
    with pytest.raises(ValueError, match=f'at most {cloud.MAX_FIELDS} point fields'):
        xyz_from_cloud(many)


def test_wrong_point_step():
    raw = pack_xyz(_grid(np.random.default_rng(7)))
    with pytest.raises(ValueError, match=r"field 'z' \(offset 8, 4 bytes\) inside point_step 8"):
        xyz_from_cloud(replace(raw, point_step=8, row_step=8 * raw.width,
                               data=raw.data[:8 * raw.width * raw.height]))
    with pytest.raises(ValueError, match='expected point_step > 0, got 0'):
        xyz_from_cloud(replace(raw, point_step=0))
    with pytest.raises(ValueError, match='expected row_step >= width \\* point_step = 60'):
        xyz_from_cloud(replace(raw, point_step=12, row_step=59))


def test_data_length_mismatch():
    raw = pack_xyz(_grid(np.random.default_rng(8)))
    with pytest.raises(ValueError, match='expected len\\(data\\) == row_step \\* height = 240 '
                                         'bytes, got 239'):
        xyz_from_cloud(replace(raw, data=raw.data[:-1]))
    with pytest.raises(ValueError, match='got 241'):
        xyz_from_cloud(replace(raw, data=raw.data + b'\0'))
    with pytest.raises(ValueError, match='expected width, height >= 0'):
        xyz_from_cloud(replace(raw, width=-1))


def test_accepts_memoryview_and_array_data():
    import array
    raw = pack_xyz(_grid(np.random.default_rng(9)))
    expected = xyz_from_cloud(raw)
    assert_array_equal(xyz_from_cloud(replace(raw, data=memoryview(raw.data))), expected)
    assert_array_equal(xyz_from_cloud(replace(raw, data=array.array('B', raw.data))),
                       expected)


def test_pack_errors():
    with pytest.raises(ValueError, match=r'expected \(n, 3\) or \(h, w, 3\) points'):
        pack_xyz(np.zeros((4, 2)))
    with pytest.raises(ValueError, match='expected height \\* width == 6 points'):
        pack_xyz(np.zeros((6, 3)), organised_shape=(4, 2))
    with pytest.raises(ValueError, match='expected columns of one'):
        pack_fields({'x': np.zeros(3), 'y': np.zeros(4)})
    with pytest.raises(ValueError, match='expected point_step >= 12'):
        pack_fields({'x': np.zeros(3, np.float32), 'y': np.zeros(3, np.float32),
                     'z': np.zeros(3, np.float32)}, point_step=8)
    with pytest.raises(ValueError, match='expected int8..float64 columns'):
        pack_fields({'x': np.zeros(3, np.complex64)})
    with pytest.raises(ValueError, match=r'expected \(\.\.\., 3\) points'):
        cloud.valid_mask(np.zeros((3, 2)))


def test_large_organised_cloud_is_vectorised():
    rng = np.random.default_rng(10)
    xyz = rng.normal(size=(772, 1032, 3)).astype(np.float32)  # a PhoXi S frame
    raw = pack_fields(_columns(xyz, rgb=np.zeros((772, 1032), np.float32)), point_step=32,
                      row_step=1032 * 32 + 64)
    assert_array_equal(xyz_from_cloud(raw), xyz)


def _cloud_msg(raw, frame_id, sec, nanosec):
    from push_perception.conversions import cloud_msg_from_raw
    from builtin_interfaces.msg import Time
    return cloud_msg_from_raw(raw, frame_id, Time(sec=sec, nanosec=nanosec))


@pytest.mark.parametrize('frame_id', ['', 'a', 'phoxi_camera', 'abcdefg'])
def test_raw_cloud_from_cdr_equals_rclpy_deserialization(frame_id):
    """Field names and frame ids of every length mod 4 exercise the CDR alignment."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import PointCloud2
    rng = np.random.default_rng(len(frame_id))
    xyz = _grid(rng, 6, 7)
    raws = [pack_xyz(xyz), pack_xyz(xyz.reshape(-1, 3), is_bigendian=True),
            pack_xyz(np.zeros((0, 3))),
            pack_fields(_columns(xyz, i=np.arange(42, dtype=np.uint8).reshape(6, 7),
                                 normal_xy=xyz[..., 0].astype(np.float64)),
                        point_step=27, row_step=7 * 27 + 3)]
    for raw in raws:
        data = serialize_message(_cloud_msg(raw, frame_id, -3, 999))
        msg = deserialize_message(data, PointCloud2)
        got, header = cloud.raw_cloud_from_cdr(data)
        assert (header.sec, header.nanosec, header.frame_id) == (-3, 999, frame_id)
        assert [(f.name, f.offset, f.datatype, f.count) for f in got.fields] == [
            (f.name, f.offset, f.datatype, f.count) for f in msg.fields]
        for name in ('width', 'height', 'point_step', 'row_step', 'is_bigendian',
                     'is_dense'):
            assert getattr(got, name) == getattr(msg, name), name
        assert bytes(got.data) == bytes(msg.data)
        assert isinstance(got.data, memoryview)  # a view of the buffer, not a copy
        if raw.width * raw.height:
            assert_array_equal(xyz_from_cloud(got), xyz_from_cloud(msg))


def test_raw_cloud_from_cdr_big_endian_encoding_and_errors():
    import struct
    # A 1-point cloud by hand in CDR_BE: header, sizes, one field, flags, data.
    body = (struct.pack('>iII', 7, 8, 3) + b'ab\0' + b'\0' + struct.pack('>II', 1, 1)
            + struct.pack('>I', 1) + struct.pack('>I', 2) + b'z\0' + b'\0\0'
            + struct.pack('>I', 0) + bytes([7]) + b'\0\0\0' + struct.pack('>I', 1)
            + bytes([1]) + b'\0\0\0' + struct.pack('>II', 4, 4)
            + struct.pack('>I', 4) + struct.pack('>f', 0.5) + bytes([1]))
    raw, header = cloud.raw_cloud_from_cdr(b'\0\0\0\0' + body)
    assert (header.sec, header.nanosec, header.frame_id) == (7, 8, 'ab')
    assert raw.fields == (Field('z', 0, 7, 1),) and raw.is_bigendian and raw.is_dense
    assert (raw.width, raw.height, raw.point_step, raw.row_step) == (1, 1, 4, 4)
    assert bytes(raw.data) == struct.pack('>f', 0.5)
    with pytest.raises(ValueError, match='expected a CDR_BE or CDR_LE encapsulation'):
        cloud.raw_cloud_from_cdr(b'\0\x07\0\0' + body)
    with pytest.raises(ValueError, match=r'expected more data .* \(truncated\)'):
        cloud.raw_cloud_from_cdr(b'\0\0\0\0' + body[:30])
    with pytest.raises(ValueError, match=r'expected a sequence of 4 bytes .* got 1 '):
        cloud.raw_cloud_from_cdr(b'\0\0\0\0' + body[:-4])
    # A field count of a million is refused before a field is read.
    many = body[:struct.calcsize('>iII') + 3 + 1 + 8] + struct.pack('>I', 10 ** 6)
    with pytest.raises(ValueError, match='expected at most 64 point fields, got 1000000'):
        cloud.raw_cloud_from_cdr(b'\0\0\0\0' + many)
