"""Pushes in the simulated cell: deterministic, physical, refused when unreachable."""

from dataclasses import replace

import numpy as np
from push_sim.heap import HeapObject, HeapState
from push_sim.objects import ObjectSpec
from push_sim.sim_cell import SimCell, SimConfig
import pytest
from yumi_motion.cell_layout import CellLayout

FAST = SimConfig(layout=CellLayout(push_speed=0.1))


def two_boxes():
    target = ObjectSpec('box', 0.05, dims=(0.05, 0.04, 0.03))
    other = ObjectSpec('box', 0.06, dims=(0.06, 0.05, 0.04))
    return HeapState(seed=0, friction=0.5, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(0, target, np.array([-0.05, 0.0, 0.015, 0, 0, 0, 1.0])),
        HeapObject(1, other, np.array([0.05, 0.09, 0.02, 0, 0, 0, 1.0]))])


# The module's SimCell (the `cell` fixture of the repository's conftest.py).
SIM_CONFIG = FAST


def test_push_moves_the_target_along_the_push_only(cell):
    cell.restore(two_boxes())
    progress = []
    result = cell.execute_push([-0.13, 0.0, 0.015], [0.0, 0.0, 0.015],
                               feedback=lambda p, tcp: progress.append((p, tcp)))
    assert result.success, result.message
    moved = result.displacement[0]
    # The box is pushed about 13 cm - (12.5 mm + 10 mm) along +x, barely sideways.
    assert 0.07 < moved[0] < 0.12
    assert abs(moved[1]) < 0.015
    assert np.linalg.norm(result.displacement[1]) < 0.002
    assert result.rotation[1] < 0.02
    assert progress[-1][0] == 1.0
    assert all(b[0] >= a[0] for a, b in zip(progress, progress[1:]))
    np.testing.assert_allclose(result.tcp_path[:, 1], 0.0, atol=0.003)
    np.testing.assert_allclose(result.tcp_path[:, 2], 0.015, atol=0.003)


def test_same_seed_same_push_result():
    results = []
    for _ in range(2):
        with SimCell(FAST) as c:
            c.load_heap(7, 6)
            push = c.execute_push([-0.15, -0.02, 0.015], [0.0, -0.02, 0.015])
            assert push.success, push.message
            results.append(np.array([o.pose[:3] for o in c.state().objects]))
    np.testing.assert_allclose(results[0], results[1], atol=1e-3)


def test_refused_push_moves_nothing(cell):
    cell.restore(two_boxes())
    before = cell.state()
    result = cell.execute_push([-0.05, 0.0, -0.01], [0.05, 0.0, -0.01])
    assert not result.success and 'below the bin floor' in result.message
    far = SimCell(replace(FAST, layout=CellLayout(
        base_to_bin=(0.95, 0.0, 0.01, 0, 0, 0.70710678, 0.70710678))))
    try:
        far.restore(two_boxes())
        result = far.execute_push([-0.13, 0.0, 0.015], [0.0, 0.0, 0.015])
        assert not result.success and 'not reachable' in result.message
        np.testing.assert_allclose(far.state().objects[0].pose, before.objects[0].pose)
    finally:
        far.close()
    np.testing.assert_allclose(cell.state().objects[0].pose, before.objects[0].pose)


def test_cancel_stops_the_push(cell):
    cell.restore(two_boxes())
    calls = {'n': 0}

    def cancel_soon():
        calls['n'] += 1
        return calls['n'] > 400

    result = cell.execute_push([-0.13, 0.0, 0.015], [0.0, 0.0, 0.015],
                               should_cancel=cancel_soon)
    assert result.canceled and not result.success
    assert result.displacement[0][0] < 0.08


@pytest.mark.parametrize('cancel', [False, True])
def test_arm_is_out_of_the_camera_view_after_a_push(cell, cancel):
    """The cloud taken after a push must show the heap, not the parked arm over it."""
    from push_core.frames import matrix_from_pose, transform_points
    cell.restore(two_boxes())
    calls = {'n': 0}

    def cancel_soon():
        calls['n'] += 1
        return cancel and calls['n'] > 400

    cell.execute_push([-0.13, 0.0, 0.015], [0.0, 0.0, 0.015], should_cancel=cancel_soon)
    points = cell.render_cloud().reshape(-1, 3).astype(np.float64)
    points = transform_points(matrix_from_pose(cell.sensor_to_bin),
                              points[np.isfinite(points).all(axis=1)])
    above_walls = points[:, 2] > cell.config.bin.size[2] + 0.01
    assert not above_walls.any(), points[above_walls].mean(axis=0)


def test_objects_added_to_a_cleared_bin_are_the_heap_and_escaped_ones_are_told(cell):
    from push_sim.heap import spawn_object
    cell.clear(seed=9, friction=0.55)
    assert cell.bodies == {} and cell.state().objects == [] and cell.friction == 0.55
    spec = ObjectSpec('box', 0.05, dims=(0.05, 0.04, 0.03))
    for obj_id, x in ((3, 0.0), (7, 0.5)):     # 7 lies beyond the bin's +x wall
        body = spawn_object(cell.client, spec, [x, 0.0, 0.02, 0, 0, 0, 1], cell.friction,
                            cell.config.objects, cell.config.cache_dir)
        cell.add_body(obj_id, body, spec)
    assert [o.id for o in cell.state().objects] == [3, 7]
    with pytest.raises(ValueError, match='expected a new object id, got 3'):
        cell.add_body(3, body, spec)
    assert cell.remove_escaped() == [7]
    assert list(cell.bodies) == [3] and list(cell.specs) == [3]
    assert cell.remove_escaped() == []
