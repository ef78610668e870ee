"""push_experiment.segmentation_benchmark: matching, summary, and one small scene."""

import numpy as np
from push_experiment import segmentation_benchmark as sb
from push_perception import record_synthetic as rs
from push_perception.pipeline import SegmentationConfig
import pytest


def test_match_found_is_one_to_one_within_tolerance():
    truth = np.array([[0.0, 0, 0], [0.05, 0, 0], [0.2, 0, 0]])
    # One cluster between the first two objects' centroids matches at most one of them.
    assert sb.match_found(np.array([[0.004, 0, 0]]), truth, 0.015) == 1
    assert sb.match_found(np.array([[0.0, 0, 0], [0.05, 0.01, 0], [0.2, 0.02, 0]]),
                          truth, 0.015) == 2
    assert sb.match_found(np.zeros((0, 3)), truth, 0.015) == 0
    # Hungarian, not greedy: the assignment that finds both.
    assert sb.match_found(np.array([[0.006, 0, 0], [0.018, 0, 0]]),
                          np.array([[0.0, 0, 0], [0.012, 0, 0]]), 0.007) == 2


def test_visible_centroids_need_enough_pixels():
    pts = np.zeros((4, 5, 3))
    pts[..., 0] = np.arange(5)
    ids = np.full((4, 5), -1)
    ids[:, :2] = 0  # 8 pixels, x = 0.5 on average
    ids[0, 4] = 1   # 1 pixel
    assert np.allclose(sb.visible_centroids(pts, ids, 8), [[0.5, 0, 0]])
    assert sb.visible_centroids(pts, ids, 9).shape == (0, 3)


def test_summary_counts_per_method_kind_and_resolution():
    rows = [{'kind': 'touching', 'resolution': '640x480', 'objects': 8,
             'euclidean': {'found': 4, 'clusters': 5}, 'edges': {'found': 8, 'clusters': 9}},
            {'kind': 'touching', 'resolution': '640x480', 'objects': 7,
             'euclidean': {'found': 3, 'clusters': 4}, 'edges': {'found': 6, 'clusters': 7}}]
    s = sb.summarise(rows)
    assert s['euclidean']['touching']['640x480'] == {'objects': 15, 'found': 7, 'clusters': 9,
                                                     'found_fraction': 0.4667}
    assert s['edges']['touching']['640x480']['found'] == 14


def test_segment_frame_on_a_synthetic_pair_of_touching_boxes():
    # The tall box's face joins the two tops in one Euclidean cluster.
    shapes = [rs.Shape('box', (0.05, 0.0), (0.05, 0.06, 0.03)),
              rs.Shape('box', (0.10, 0.0), (0.05, 0.06, 0.06))]
    cam = rs.Camera(width=640, height=480, f=427.0 * 640 / 256)
    depth, hit = rs.render(shapes, cam)
    points = rs.sensor_points(depth, cam).astype(np.float32)
    points[~np.isfinite(depth)] = np.nan
    args = sb.parse_args([])
    row = sb.segment_frame(points, hit, SegmentationConfig().sensor_to_bin, args)
    assert row['objects'] == 2
    assert row['edges'] == {'clusters': 2, 'found': 2}
    assert row['euclidean']['found'] < 2


@pytest.mark.slow_physics
def test_one_small_scene_of_each_kind_is_seeded():
    args = sb.parse_args(['--scenes', '1', '--pile', '4', '--resolutions', '320x240',
                          '--min-pixels', '100'])
    a, b = sb.run(args), sb.run(args)
    assert a == b
    assert [r['kind'] for r in a['scenes']] == ['touching', 'separated']
    sep = a['scenes'][1]
    assert sep['objects'] >= 2 and sep['euclidean']['found'] == sep['objects']
