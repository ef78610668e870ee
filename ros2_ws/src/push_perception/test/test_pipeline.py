"""push_perception.pipeline: SegmentationConfig and segment_cloud end to end."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from push_core.frames import matrix_from_pose, transform_points
from push_perception.filters import interior_mask
from push_perception.pipeline import _interior_points, segment_cloud, SegmentationConfig
import pytest

# The inverse of the cell's sensor_to_bin [0, 0, 0.8, 1, 0, 0, 0] is itself.
BIN_TO_SENSOR = (0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0)


def _floor(rng, n=20000):
    return np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.15, 0.15, n),
                            rng.normal(0, 3e-4, n)])


def _box_top(rng, centre, half=0.015, z=0.03, n=800):
    return np.column_stack([rng.uniform(-half, half, (n, 2)) + centre, np.full(n, z)])


def _walls(rng, n=4000):
    z = rng.uniform(0, 0.1, n)
    y = rng.uniform(-0.15, 0.15, n)
    return np.column_stack([np.where(rng.random(n) < 0.5, -0.2, 0.2), y, z])


def _sensor(points_bin, dtype=np.float32):
    return transform_points(matrix_from_pose(BIN_TO_SENSOR), points_bin).astype(dtype)


def test_three_objects_with_floor_walls_and_invalid_points():
    rng = np.random.default_rng(0)
    centres = [(-0.1, -0.05), (0.05, 0.08), (0.17, -0.12)]  # the last near a corner
    tops = [_box_top(rng, c) for c in centres]
    pts = _sensor(np.vstack([_floor(rng), _walls(rng), *tops]))
    pts[rng.random(len(pts)) < 0.05] = np.nan
    pts[rng.random(len(pts)) < 0.05] = 0.0
    timings = {}
    objs = segment_cloud(pts, SegmentationConfig(), timings)
    assert set(timings) == {'valid', 'transform', 'crop', 'voxel', 'cluster', 'objects'}
    assert len(objs) == 3
    found = sorted(objs, key=lambda o: o.centroid[0])
    for obj, c in zip(found, centres):
        assert_allclose(obj.centroid[:2], c, atol=1.5e-3)
        assert obj.height == pytest.approx(0.03, abs=1e-6)
        assert abs(obj.footprint).max() > 0
        assert obj.points.shape[0] > 600


def test_organised_input_and_floor_only_and_empty():
    rng = np.random.default_rng(1)
    cfg = SegmentationConfig()
    grid = _sensor(np.vstack([_floor(rng, 19200), _box_top(rng, (0, 0), n=0)])).reshape(
        120, 160, 3)
    assert segment_cloud(grid, cfg) == []  # a bin with no objects
    assert segment_cloud(np.zeros((0, 3)), cfg) == []
    assert segment_cloud(np.full((10, 3), np.nan), cfg) == []
    one = segment_cloud(_sensor(_box_top(rng, (0, 0))), cfg)
    assert len(one) == 1


def test_refit_floor_in_the_pipeline():
    rng = np.random.default_rng(2)
    floor = _floor(rng)
    floor[:, 2] += 0.004 + 0.01 * floor[:, 0]  # calibration 4 mm high and tilted
    pts = _sensor(np.vstack([floor, _box_top(rng, (0.0, 0.0), z=0.035)]))
    cfg = SegmentationConfig(floor_margin=0.005)
    assert len(segment_cloud(pts, cfg)) > 1  # floor leaks through
    objs = segment_cloud(pts, SegmentationConfig(floor_margin=0.005, refit_floor=True))
    assert len(objs) == 1 and objs[0].points.shape[0] == 800


def test_voxel_size_zero_and_max_points():
    rng = np.random.default_rng(3)
    pts = _sensor(np.vstack([_box_top(rng, (0, 0), n=200), _box_top(rng, (0.1, 0), n=200)]))
    assert len(segment_cloud(pts, SegmentationConfig(voxel_size=0.0))) == 2
    with pytest.raises(ValueError, match='expected at most max_points = 100 points, got 400'):
        segment_cloud(pts, SegmentationConfig(max_points=100))
    with pytest.raises(ValueError, match=r'expected \(n, 3\) or \(h, w, 3\) points'):
        segment_cloud(np.zeros(3), SegmentationConfig())


@pytest.mark.parametrize('field,value', [
    ('voxel_size', -0.1), ('cluster_tolerance', 0.0), ('min_cluster_size', 0),
    ('max_cluster_size', 5), ('floor_margin', -1.0), ('wall_margin', 0.2),
    ('floor_band', 0.0), ('max_points', 0)])
def test_config_validation(field, value):
    with pytest.raises(ValueError, match=f'expected a valid {field}'):
        SegmentationConfig(**{'min_cluster_size': 10, field: value})


def test_config_normalises_pose_and_bin():
    cfg = SegmentationConfig(sensor_to_bin=[0, 0, 0.8, 2, 0, 0, 0], bin_size=[0.5, 0.4, 0.2])
    assert cfg.sensor_to_bin == (0, 0, 0.8, 1, 0, 0, 0)
    assert cfg.bin_size == (0.5, 0.4, 0.2)
    with pytest.raises(ValueError, match='expected bin_size'):
        SegmentationConfig(bin_size=[0.4, 0.3])
    with pytest.raises(ValueError, match='expected a non-zero quaternion'):
        SegmentationConfig(sensor_to_bin=[0] * 7)


def test_zero_points_masked_when_the_sensor_origin_is_inside_the_bin():
    rng = np.random.default_rng(4)
    pose = (0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0)  # (0, 0, 0) would map to z = 5 cm
    top = _box_top(rng, (0.05, 0.05), z=0.03) - [0, 0, 0.05]
    pts = np.vstack([top, np.zeros((300, 3))])
    objs = segment_cloud(pts, SegmentationConfig(sensor_to_bin=pose))
    assert len(objs) == 1 and objs[0].points.shape[0] == 800
    # Columns (the zero-copy path of segmentation_node) give the same result.
    cols = (pts[:, 0], pts[:, 1], pts[:, 2])
    again = segment_cloud(cols, SegmentationConfig(sensor_to_bin=pose))
    assert_allclose(again[0].centroid, objs[0].centroid)
    with pytest.raises(ValueError, match='expected x, y, z columns of one shape'):
        segment_cloud((pts[:, 0], pts[:, 1], pts[:5, 2]), SegmentationConfig())


def _column_transform(a_T_b, points):
    """transform_points' float32 arithmetic (one column at a time) in any dtype: what the
    chunked crop computes; for float64 transform_points uses a matmul (the sim's)."""
    if points.dtype == np.float32:
        return transform_points(a_T_b, points)
    rot, t = a_T_b[:3, :3], a_T_b[:3, 3]
    out = np.empty_like(points)
    for k in range(3):
        out[:, k] = points[:, 0] * rot[k, 0]
        out[:, k] += points[:, 1] * rot[k, 1]
        out[:, k] += points[:, 2] * rot[k, 2]
        out[:, k] += t[k]
    return out


@pytest.mark.parametrize('dtype', [np.float32, np.float64, np.dtype('>f4')])
@pytest.mark.parametrize('pose', [BIN_TO_SENSOR, (0.01, -0.02, 0.79, 0.999, 0.03, -0.02, 0.01),
                                  (0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0),
                                  (0.013, -0.021, 0.81, 0.0, 1.0, 0.0, 0.0)])
def test_interior_points_bit_for_bit_as_transform_then_crop(dtype, pose):
    """The chunked select + transform + crop equals transforming every point, then the crop
    (signed-permutation rotations with float32 columns: by exact sensor intervals)."""
    rng = np.random.default_rng(5)
    cfg = SegmentationConfig(sensor_to_bin=pose)
    bin_pts = np.vstack([_floor(rng, 5000), _walls(rng, 2000), _box_top(rng, (0.05, 0), n=500),
                         rng.uniform([-0.3, -0.25, -0.05], [0.3, 0.25, 0.15], (5000, 3))])
    # Points on the crop's boundaries (floor margin, wall top, wall margins).
    edge = rng.uniform([-0.2, -0.15, 0], [0.2, 0.15, 0.1], (2000, 3))
    edge[:500, 2], edge[500:1000, 2] = cfg.floor_margin, cfg.bin_size[2]
    edge[1000:1500, 0] = 0.2 - cfg.wall_margin
    edge[1500:, 1] = -(0.15 - cfg.wall_margin)
    bin_T_sensor = matrix_from_pose(pose)
    inverse = transform_points(bin_T_sensor, np.zeros((1, 3)))  # pose^-1 from R^T, -R^T t
    rot = transform_points(bin_T_sensor, np.eye(3)) - inverse
    sensor = (np.vstack([bin_pts, edge]) - inverse) @ rot.T
    sensor = np.vstack([sensor, np.zeros((50, 3)), np.full((50, 3), np.nan)])
    sensor[rng.random(len(sensor)) < 0.02, 0] = np.nan  # NaN x only
    sensor = sensor.astype(dtype)
    cols = tuple(sensor[:, k] for k in range(3))
    all_bin = _column_transform(bin_T_sensor, sensor.astype(np.result_type(dtype, np.float32)))
    keep = interior_mask(all_bin, cfg.bin_size, cfg.floor_margin, cfg.wall_margin)
    mask_zeros = cfg.floor_margin < pose[2] <= cfg.bin_size[2]
    if mask_zeros:
        keep &= (sensor != 0).any(axis=1)
    for chunk in (1000, 32768):  # several chunks and one
        index, pts = _interior_points(*cols, cfg, mask_zeros, chunk)
        assert_array_equal(index, np.flatnonzero(keep))
        assert pts.dtype == all_bin.dtype
        assert_array_equal(pts, all_bin[keep])
    assert keep.sum() > 2000
