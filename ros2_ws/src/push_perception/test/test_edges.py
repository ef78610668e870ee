"""push_perception.edges and segment_cloud(segmentation_method='edges'): known answers."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from push_perception import record_synthetic as rs
from push_perception.edges import block_size, EdgeParams, split_and_merge
from push_perception.pipeline import segment_cloud, SegmentationConfig
import pytest

EUCLIDEAN = SegmentationConfig(segmentation_method='euclidean')
EDGES = SegmentationConfig(segmentation_method='edges')


def _organised(height):
    """Sensor-frame (h, w, 3) cloud of a height map seen straight down from z = 0.8.

    Pixel (i, j) sees bin point (x_j, y_i) on a 2 mm grid (orthographic); NaN heights
    are invalid pixels. The cell's sensor_to_bin maps (x, y, z) -> (x, -y, 0.8 - z).
    """
    h, w = height.shape
    y, x = np.mgrid[0:h, 0:w] * 0.002
    x, y = x - (w - 1) * 0.001, y - (h - 1) * 0.001
    return np.stack([x, -y, 0.8 - height], axis=-1).astype(np.float32)


def _grid(h=140, w=190):
    y, x = np.mgrid[0:h, 0:w] * 0.002
    return x - (w - 1) * 0.001, y - (h - 1) * 0.001


def _wedges(sign):
    """Two planes sloping at 0.4 meeting at x = 0: a valley (sign +1) or a ridge (-1)."""
    x, y = _grid()
    inside = (np.abs(x) < 0.04) & (np.abs(y) < 0.03)
    z = 0.02 + 0.016 * (sign < 0) + sign * 0.4 * np.abs(x)
    return np.where(inside, z, 0.0), x


def _render(shapes, width=256, height=192, noise_seed=None):
    cam = rs.Camera(width=width, height=height, f=427.0 * width / 256)
    depth, _ = rs.render(shapes, cam)
    if noise_seed is None:
        xyz = rs.sensor_points(depth, cam)
        return np.where(np.isfinite(xyz), xyz, np.nan).astype(np.float32)
    xyz, valid = rs.noisy_frame(depth, cam, np.random.default_rng(noise_seed))
    return np.where(valid[..., None], xyz, np.nan).astype(np.float32)


def test_a_concave_crease_splits_one_cluster_in_two():
    z, x = _wedges(+1)
    cloud = _organised(z)
    assert len(segment_cloud(cloud, EUCLIDEAN)) == 1
    objects = segment_cloud(cloud, EDGES)
    assert len(objects) == 2
    sides = sorted(np.sign(o.centroid[0]) for o in objects)
    assert sides == [-1, 1]
    for o in objects:  # each half's centroid: x = +-0.02 (the middle of its slope)
        assert_allclose(abs(o.centroid[0]), 0.02, atol=0.004)


def test_a_convex_ridge_stays_one_object():
    z, _ = _wedges(-1)
    objects = segment_cloud(_organised(z), EDGES)
    assert len(objects) == 1
    assert_allclose(objects[0].centroid[:2], [0.0, 0.0], atol=0.002)


def _two_boxes(ramp):
    """Two touching boxes, tops 30 mm and 38.5 mm high, meeting at x = 0; with
    ``ramp`` the taller one's face is a steep 8 mm slope (seen as surface)."""
    x, y = _grid()
    inside = (np.abs(x) < 0.04) & (np.abs(y) < 0.03)
    tall = np.clip(x / 0.008, 0, 1) if ramp else (x >= 0)
    return np.where(inside, 0.03 + 0.0085 * tall, 0.0)


@pytest.mark.parametrize('ramp', [False, True], ids=['depth edge', 'crease'])
@pytest.mark.parametrize('noise', [0.0, 2e-4])
def test_two_touching_boxes_of_different_height_are_split(ramp, noise):
    z = _two_boxes(ramp)
    z = z + np.random.default_rng(5).normal(0, noise, z.shape) * (z > 0)
    cloud = _organised(z)
    assert len(segment_cloud(cloud, EUCLIDEAN)) == 1
    objects = sorted(segment_cloud(cloud, EDGES), key=lambda o: o.centroid[0])
    assert len(objects) == 2
    assert_allclose(objects[0].centroid[:2], [-0.02, 0.0], atol=0.003)
    assert_allclose(objects[1].centroid[:2], [0.02, 0.0], atol=0.004)
    assert objects[1].height == pytest.approx(0.0385, abs=0.002)


def test_one_object_cut_by_a_band_of_invalid_pixels_is_merged_back():
    x, y = _grid()
    z = np.where((np.abs(x) < 0.04) & (np.abs(y) < 0.03), 0.03, 0.0)
    z[:, np.abs(x[0]) < 0.003] = np.nan  # 3 invalid columns across the box
    cloud = _organised(z)
    for config in (EUCLIDEAN, EDGES):
        objects = segment_cloud(cloud, config)
        assert len(objects) == 1
        assert_allclose(objects[0].centroid, [0.0, 0.0, 0.03], atol=0.001)


def test_floor_between_two_boxes_separates_them():
    # 4 mm of floor: within the 10 mm cluster tolerance, but observed surface.
    x, y = _grid()
    box = (np.abs(y) < 0.03) & (np.abs(np.abs(x) - 0.022) < 0.02)
    z = np.where(box, 0.03, 0.0)
    cloud = _organised(z)
    assert len(segment_cloud(cloud, EUCLIDEAN)) == 1
    objects = sorted(segment_cloud(cloud, EDGES), key=lambda o: o.centroid[0])
    assert len(objects) == 2
    assert_allclose([o.centroid[0] for o in objects], [-0.022, 0.022], atol=0.001)


def test_invalid_points_are_neither_edges_nor_surface():
    z, _ = _wedges(+1)
    cloud = _organised(z)
    rng = np.random.default_rng(7)
    holes = rng.random(z.shape) < 0.05
    with_nan = cloud.copy()
    with_nan[holes] = np.nan
    with_zeros = cloud.copy()
    with_zeros[holes] = 0.0  # the PhoXi driver's invalid point
    reference = segment_cloud(cloud, EDGES)
    for broken in (with_nan, with_zeros):
        objects = segment_cloud(broken, EDGES)
        assert len(objects) == len(reference) == 2
        for a, b in zip(sorted(objects, key=lambda o: o.centroid[0]),
                        sorted(reference, key=lambda o: o.centroid[0])):
            assert_allclose(a.centroid, b.centroid, atol=0.001)


def test_empty_and_degenerate_clouds():
    assert segment_cloud(np.zeros((0, 0, 3), np.float32), EDGES) == []
    assert segment_cloud(np.full((4, 5, 3), np.nan, np.float32), EDGES) == []
    assert segment_cloud(np.zeros((1, 1, 3), np.float32), EDGES) == []
    assert segment_cloud(_organised(np.zeros((140, 190))), EDGES) == []  # floor only
    # An unorganised cloud (or one row, ROS's unorganised PointCloud2) has no image:
    # the Euclidean clusters.
    z, _ = _wedges(+1)
    flat = _organised(z).reshape(-1, 3)
    assert len(segment_cloud(flat, EDGES)) == len(segment_cloud(flat, EUCLIDEAN)) == 1
    assert len(segment_cloud(flat[None], EDGES)) == 1


def test_split_and_merge_without_clusters_or_with_bad_shapes():
    pts = np.zeros((3, 3))
    out = split_and_merge(pts, [-1, -1, -1], [0, 1, 2], (2, 2), np.ones((2, 2), bool),
                          (0, 0, 0.8), EdgeParams(block=1))
    assert_array_equal(out, [-1, -1, -1])
    with pytest.raises(ValueError, match=r'expected \(m, 3\) points'):
        split_and_merge(pts, [0, 0], [0, 1, 2], (2, 2), np.ones((2, 2), bool), (0, 0, 0.8))
    with pytest.raises(ValueError, match='expected a valid depth_jump'):
        EdgeParams(depth_jump=0)
    with pytest.raises(ValueError, match=r'expected segmentation_method one of '
                                         r'\[.euclidean., .edges.\], got .lccp.'):
        SegmentationConfig(segmentation_method='lccp')


def test_block_size_follows_the_width():
    assert [block_size(w, EdgeParams()) for w in (190, 640, 1032, 2064)] == [1, 3, 5, 10]
    assert block_size(1032, EdgeParams(block=2)) == 2


def test_seeded_noisy_frames_give_the_same_labels():
    shapes = [rs.Shape('box', (0.05, 0.0), (0.04, 0.05, 0.03)),
              rs.Shape('cylinder', (0.1, 0.0), (0.06, 0.06, 0.06))]
    a = segment_cloud(_render(shapes, noise_seed=11), EDGES)
    b = segment_cloud(_render(shapes, noise_seed=11), EDGES)
    assert [len(o.points) for o in a] == [len(o.points) for o in b]
    for oa, ob in zip(a, b):
        assert_array_equal(oa.centroid, ob.centroid)


@pytest.mark.parametrize('case', ['split', 'dropped', 'orphan', 'empty'])
def test_piece_sizes_are_the_counts_of_the_ids(case):
    """piece_ids_and_sizes returns np.bincount of its ids (the pipeline's ranking)."""
    from push_perception.edges import piece_ids_and_sizes
    from push_perception.pipeline import label_cloud
    z, _ = _wedges(+1)
    cloud = _organised(z)
    cfg = SegmentationConfig(segmentation_method='euclidean')
    pts, lab, idx = label_cloud(cloud, cfg)
    if case == 'dropped':
        lab = np.where(np.arange(lab.shape[0]) % 7 == 0, -1, lab)
    elif case == 'orphan':  # blocks too few for a piece: the cluster stays whole
        lab = lab.copy()
        lab[:3] = lab.max() + 1
        pts[:3] = pts[-1]
    elif case == 'empty':
        lab = np.full_like(lab, -1)
    valid = np.ones(cloud.shape[:2], bool)
    params = EdgeParams(block=1)
    ids, sizes = piece_ids_and_sizes(pts, lab, idx, cloud.shape[:2], valid, (0, 0, 0.8),
                                     params)
    counts = np.bincount(ids)
    assert_array_equal(sizes[:counts.shape[0]], counts)
    assert not sizes[counts.shape[0]:].any()
