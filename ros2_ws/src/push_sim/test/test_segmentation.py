"""The simulated cloud of a known scene segments (push_perception) to the right objects."""

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_perception import pipeline
from push_sim.camera import CameraParams
from push_sim.heap import HeapObject, HeapState
from push_sim.objects import ObjectSpec
from push_sim.sim_cell import SimCell, SimConfig
import pytest


def known_scene():
    specs = [ObjectSpec('box', 0.06, dims=(0.06, 0.04, 0.03)),
             ObjectSpec('cylinder', 0.08, dims=(0.02, 0.08)),
             ObjectSpec('box', 0.05, dims=(0.05, 0.05, 0.05))]
    poses = [[-0.1, -0.06, 0.015, 0, 0, 0, 1], [0.05, 0.07, 0.04, 0, 0, 0, 1],
             [0.1, -0.05, 0.025, 0, 0, 0.3826834, 0.9238795]]
    return HeapState(seed=0, friction=0.5, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(i, s, np.array(p, dtype=np.float64))
        for i, (s, p) in enumerate(zip(specs, poses))])


def test_known_scene_segments_to_its_objects():
    with SimCell(SimConfig(with_robot=False, camera=CameraParams(width=320, height=240))) as cell:
        cell.restore(known_scene())
        points, ids = cell.render()
        config = pipeline.SegmentationConfig(sensor_to_bin=cell.sensor_to_bin,
                                             bin_size=cell.config.bin.size)
        found = pipeline.segment_cloud(points, config)
        truth = cell.ground_truth()
    assert len(found) == 3
    bin_T = matrix_from_pose(cell.sensor_to_bin)
    for obj in truth:
        # The visible points above the floor margin, as perception sees them.
        visible = transform_points(bin_T, points[ids == obj.id])
        visible = visible[visible[:, 2] > config.floor_margin]
        match = min(found, key=lambda f: np.linalg.norm(f.centroid - visible.mean(0)))
        np.testing.assert_allclose(match.centroid, visible.mean(0), atol=0.005)
        assert match.height == pytest.approx(obj.height, abs=0.004)
    assert len({min(range(3), key=lambda i: np.linalg.norm(found[i].centroid - o.com[:3]))
                for o in truth}) == 3
