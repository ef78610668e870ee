"""push_perception.conversions: messages <-> numpy."""

from builtin_interfaces.msg import Time
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from push_perception import cloud, conversions
from push_perception.objects import objects_from_labels
import pytest
from sensor_msgs.msg import PointCloud2, PointField


def test_points_roundtrip_drops_invalid():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(100, 3))
    pts[5] = np.nan
    pts[7] = 0.0
    msg = conversions.cloud_msg_from_points(pts, 'phoxi_camera', Time(sec=3, nanosec=4))
    assert isinstance(msg, PointCloud2)
    assert (msg.height, msg.width, msg.point_step) == (1, 100, 12)
    assert msg.header.frame_id == 'phoxi_camera' and msg.header.stamp.sec == 3
    assert [f.name for f in msg.fields] == ['x', 'y', 'z']
    assert all(f.datatype == PointField.FLOAT32 for f in msg.fields)
    assert not msg.is_dense
    out = conversions.points_from_cloud_msg(msg)
    assert out.dtype == np.float64
    assert_allclose(out, np.delete(pts, [5, 7], axis=0), atol=1e-6)
    assert conversions.cloud_msg_from_points(pts[:3], 'f').is_dense


def test_points_from_organised_padded_message():
    rng = np.random.default_rng(1)
    xyz = rng.normal(size=(4, 6, 3)).astype(np.float32)
    raw = cloud.pack_fields({'x': xyz[..., 0], 'y': xyz[..., 1], 'z': xyz[..., 2],
                             'rgb': np.zeros((4, 6), np.float32)}, point_step=32,
                            row_step=6 * 32 + 8, is_bigendian=True)
    msg = conversions.cloud_msg_from_raw(raw, 'phoxi_camera')
    assert_array_equal(conversions.points_from_cloud_msg(msg), xyz.reshape(-1, 3))


def test_float64_message_rejected():
    msg = conversions.cloud_msg_from_points(np.zeros((2, 3)) + 1, 'f')
    for f in msg.fields:
        f.datatype = PointField.FLOAT64
    with pytest.raises(ValueError, match="expected FLOAT32 .* for field 'x', got FLOAT64"):
        conversions.points_from_cloud_msg(msg)
    with pytest.raises(ValueError, match=r'expected \(n, 3\) points'):
        conversions.cloud_msg_from_points(np.zeros((2, 2)), 'f')


def test_scene_and_markers():
    rng = np.random.default_rng(2)
    pts = np.vstack([rng.uniform(0, 0.03, (50, 3)), rng.uniform(0.1, 0.13, (40, 3))])
    objs = objects_from_labels(pts, np.r_[np.zeros(50, int), np.ones(40, int)])
    stamp = Time(sec=7, nanosec=8)
    scene = conversions.scene_msg_from_objects(objs, 'bin', stamp)
    assert scene.header.frame_id == 'bin' and scene.header.stamp == stamp
    assert [o.id for o in scene.objects] == [0, 1]
    o = scene.objects[1]
    assert o.num_points == 40 and o.points.width == 40
    assert o.points.header.frame_id == 'bin'
    assert_allclose([o.centroid.x, o.centroid.y, o.centroid.z], pts[50:].mean(axis=0))
    assert o.height == pytest.approx(pts[50:, 2].max(), abs=1e-6)
    assert len(o.footprint.points) >= 3
    assert_allclose(conversions.points_from_cloud_msg(o.points), pts[50:], atol=1e-7)
    markers = conversions.marker_array_from_objects(objs, 'bin', stamp)
    assert len(markers.markers) == 1 + 3 * 2
    assert markers.markers[0].action == markers.markers[0].DELETEALL
    assert conversions.scene_msg_from_objects([], 'bin').objects == []


def test_footprint_points_equal_the_constructors():
    from geometry_msgs.msg import Point32
    from push_perception.conversions import _point32s
    xy = [(0.1, -0.2), (1e-30, 3.5), (-0.0, 0.0)]
    assert _point32s(xy) == [Point32(x=x, y=y, z=0.0) for x, y in xy]
