"""push_perception.record_synthetic: renderer, ground truth, recordings."""

import json

import numpy as np
from numpy.testing import assert_allclose
from push_core.frames import matrix_from_pose, transform_points
from push_perception import record_synthetic as rs
from push_perception.bag import read_messages, typestore
from push_perception.cloud import valid_mask, xyz_from_cloud
import pytest


def test_render_box_and_cylinder_depths():
    cam = rs.Camera()
    box = rs.Shape('box', (0.0, 0.0), (0.05, 0.04, 0.03))
    cyl = rs.Shape('cylinder', (0.1, 0.05), (0.04, 0.04, 0.05))
    depth, hit = rs.render([box, cyl], cam)
    v, u = int(cam.cy), int(cam.cx)
    assert hit[v, u] == 0 and depth[v, u] == pytest.approx(0.8 - 0.03)
    # The cylinder top seen from the camera: its centre projects to x right, y down.
    pu = int(round(cam.cx + cam.f * 0.1 / 0.75))
    pv = int(round(cam.cy + cam.f * -0.05 / 0.75))
    assert hit[pv, pu] == 1 and depth[pv, pu] == pytest.approx(0.75)
    assert (hit == -1).sum() > 0.8 * hit.size  # mostly bin floor
    corner = depth[0, 0]
    assert 0.8 <= corner < 0.9  # wall or table, not inf


def test_scene_placement_touching_and_separation():
    rng = np.random.default_rng(0)
    shapes = rs.random_scene(rng, 2, 2)
    assert len(shapes) == 6
    touches = rs.touching(shapes)
    assert touches[0] == [1] and touches[1] == [0] and touches[2] == [3]
    assert touches[4] == [] and touches[5] == []
    for i in range(6):
        for j in range(i + 1, 6):
            if j not in touches[i]:
                assert shapes[i].footprint().distance(shapes[j].footprint()) >= 0.03
    with pytest.raises(RuntimeError, match='could not place'):
        rs.random_scene(rng, 60, 0, tries=50)


def test_ground_truth_centroid_is_mean_of_visible_surface():
    cam = rs.Camera()
    box = rs.Shape('box', (0.0, 0.0), (0.05, 0.04, 0.03))
    depth, hit = rs.render([box], cam)
    xyz, valid = rs.noisy_frame(depth, cam, np.random.default_rng(1), sigma=0.0)
    truth = rs.ground_truth([box], depth, hit, valid, cam)
    seen = transform_points(matrix_from_pose(rs.SENSOR_TO_BIN), xyz[(hit == 0) & valid])
    assert_allclose(truth[0]['centroid'], seen.mean(axis=0), atol=1e-6)
    assert truth[0]['centroid'][2] == pytest.approx(0.03, abs=2e-3)  # mostly the top
    assert truth[0]['touches'] == [] and truth[0]['height'] == 0.03


def test_sensor_model_invalid_fractions():
    cam = rs.Camera()
    depth, _ = rs.render([], cam)
    xyz, valid = rs.noisy_frame(depth, cam, np.random.default_rng(2))
    assert_allclose(valid_mask(xyz), valid)
    nan = np.isnan(xyz).any(axis=-1).mean()
    zero = (xyz == 0).all(axis=-1).mean()
    assert 0.005 < nan < 0.03 and 0.005 < zero < 0.02
    assert xyz.dtype == np.float32


def test_record_scene_writes_bag_and_json(tmp_path):
    rs.main(['--out', str(tmp_path), '--scene', 'separated_3', '--frames', '2',
             '--storage', 'sqlite3'])
    truth = json.loads((tmp_path / 'separated_3.json').read_text())
    assert set(truth) >= {'bin_size', 'sensor_to_bin', 'frame_id', 'frames', 'source', 'seed'}
    assert truth['source'] == 'synthetic' and len(truth['frames']) == 2
    msgs = list(read_messages(tmp_path / 'separated_3', '/camera/points'))
    assert [m.timestamp_ns for m in msgs] == [f['stamp_ns'] for f in truth['frames']]
    msg = typestore().deserialize_cdr(msgs[0].data, msgs[0].msgtype)
    assert [f.name for f in msg.fields] == ['x', 'y', 'z', 'rgb', 'normal_x', 'normal_y',
                                            'normal_z', 'confidence']
    assert (msg.height, msg.width, msg.point_step) == (192, 256, 32)
    assert xyz_from_cloud(msg).shape == (192, 256, 3)
    with pytest.raises(ValueError, match='expected layout phoxi or xyz'):
        rs.pack_frame(np.zeros((2, 2, 3), np.float32), np.zeros((2, 2), int),
                      np.ones((2, 2), bool), 'kinect')
