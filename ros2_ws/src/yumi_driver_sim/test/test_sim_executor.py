"""The simulated cell behind driver_node mode sim, without a graph."""

import json

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
import pytest

from yumi_driver_sim.camera import CameraParams
from yumi_driver_sim.sim_cell import SimConfig
from yumi_driver_sim.sim_executor import SimExecutor


@pytest.fixture(scope='module')
def sim(tmp_path_factory):
    executor = SimExecutor(SimConfig(camera=CameraParams(width=96, height=72),
                                     cache_dir=str(tmp_path_factory.mktemp('cache'))))
    yield executor
    executor.close()


def test_frames_before_a_heap_and_reuse_until_the_heap_moves(sim):
    assert not sim.has_heap and sim.frame() is None
    message, state = sim.load_heap(3, 3)
    assert message == 'heap seed 3: 3 objects settled'
    assert len(json.loads(state)['objects']) == 3
    first = sim.frame()
    assert first.points.shape == (72, 96, 3) and first.rgb.shape == (72, 96, 3)
    assert sim.frame(reuse=True) is first
    # A new render has new noise.
    second = sim.frame()
    assert second is not first
    assert not np.array_equal(second.points, first.points, equal_nan=True)
    # Visible points are the object's pixels mapped into the bin frame.
    obj = second.truth[0]
    bin_T_sensor = matrix_from_pose(sim.camera.sensor_to_bin)
    np.testing.assert_allclose(second.visible[obj.id], transform_points(
        bin_T_sensor, second.points[second.ids == obj.id].astype(np.float64)))
    # Loading again clears the frame kept for reuse.
    sim.load_heap(3, 3)
    assert sim.frame(reuse=True) is not second


def test_push_refused_canceled_and_executed(sim):
    sim.load_heap(1, 2)
    before = sim.frame()
    refused = sim.execute_push((0.0, 0.0, 0.5), (0.05, 0.0, 0.5))
    assert not refused.success and 'push height' in refused.message and not refused.arm
    assert sim.frame(reuse=True) is not before  # a refused push still drops the cache
    progress = []
    canceled = sim.execute_push((-0.15, -0.05, 0.015), (0.0, -0.05, 0.015),
                                feedback=lambda p, tcp: progress.append(p),
                                should_cancel=lambda: len(progress) >= 3)
    assert canceled.canceled and not canceled.success and canceled.message == 'canceled'
    assert 3 <= len(progress) and max(progress) < 0.5
