from grasp_quality import conversions, synthetic
from grasp_quality.evaluate import GraspResult
from grasp_quality.geometry import random_rotations
import numpy as np
import pytest


def _matrix(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_quaternion_round_trip_including_half_turns():
    rots = list(random_rotations(np.random.default_rng(0), 200, 2.0))
    rots += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1, 1])]
    for rot in rots:
        np.testing.assert_allclose(_matrix(conversions.quaternion_from_matrix(rot)), rot,
                                   atol=1e-12)


def test_cluster_round_trip_and_frame_check():
    observed, _ = synthetic.observe_mesh_scene([synthetic.box_object(0.03, (0.05, 0, 0.015))])
    scene = conversions.scene_msg_from_observed(observed)
    cluster = scene.objects[0]
    assert cluster.num_points == len(observed[0].points)
    assert cluster.height == pytest.approx(0.03)
    assert cluster.centroid.x == pytest.approx(0.05, abs=1e-3)
    back = conversions.observed_objects_from_scene_msg(scene)[0]
    np.testing.assert_allclose(back.points, observed[0].points, atol=1e-7)  # float32
    np.testing.assert_allclose(back.footprint, observed[0].footprint, atol=1e-7)
    conversions.check_cluster_frames(scene)  # clouds in the scene's frame
    cluster.points.header.frame_id = ''
    conversions.check_cluster_frames(scene)  # '' is taken as the scene's frame
    cluster.points.header.frame_id = 'phoxi_camera'
    with pytest.raises(ValueError, match=r"expected object 0 points in the scene's frame "
                       r"'bin', got frame 'phoxi_camera' \(grasp_quality does not "
                       'transform clouds'):
        conversions.check_cluster_frames(scene)
    scene.header.frame_id = 'phoxi_camera'
    with pytest.raises(ValueError, match="got frame 'phoxi_camera'"):
        conversions.observed_objects_from_scene_msg(scene)


def test_grasp_message_fields():
    rot = random_rotations(np.random.default_rng(1), 1, 1.0)[0]
    msg = conversions.grasp_msg_from_result(
        GraspResult('suction', 7, np.array([0.1, -0.02, 0.03]), rot, 0.0, 0.75))
    assert (msg.kind, msg.object_id, msg.quality, msg.width) == ('suction', 7, 0.75, 0.0)
    assert (msg.pose.position.x, msg.pose.position.y) == (0.1, -0.02)
    np.testing.assert_allclose(_matrix(msg.pose.orientation), rot, atol=1e-12)
