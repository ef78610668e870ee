"""The output area: the tray beside the bin, seen by the camera but never segmented, and
a carry that leaves the bin's physics exactly as taking the object out does."""

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_perception.pipeline import segment_cloud, SegmentationConfig
from push_sim import camera, heap
from push_sim.bin_world import BinParams
from push_sim.grasp_execution import execute_grasp
from push_sim.heap import HeapObject, HeapState
from push_sim.objects import ObjectSpec
from push_sim.output_area import OutputArea, OutputAreaParams, tray_box
from push_sim.sim_cell import SimConfig
import pybullet
import pytest

PLACE = (0.0, -0.22, 0.15)   # driver_node's default place_pose
DOWN_X = np.column_stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
DOWN_Y = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])
BOX = ObjectSpec('box', 0.05, dims=(0.04, 0.03, 0.05))

SIM_CONFIG = SimConfig(with_robot=False, noise=False)


def test_the_tray_stands_beside_the_wall_the_place_point_is_beyond():
    centre, half = tray_box(PLACE, BinParams(), OutputAreaParams())
    # Near wall 1 cm outside the bin's outer wall (y = -0.16): interior -0.18..-0.33.
    np.testing.assert_allclose(centre, [0.0, -0.255])
    np.testing.assert_allclose(half, [0.15, 0.075])
    centre, half = tray_box((0.25, 0.05, 0.15), BinParams(), OutputAreaParams())
    np.testing.assert_allclose(centre, [0.305, 0.05])      # beyond +x: long along y
    np.testing.assert_allclose(half, [0.075, 0.15])
    for place in ((0.0, -0.17, 0.15), (0.0, -0.34, 0.15), (0.0, 0.0, 0.15)):
        with pytest.raises(ValueError, match='place point over the output tray'):
            tray_box(place, BinParams(), OutputAreaParams())
    with pytest.raises(ValueError, match='output tray size'):
        OutputAreaParams(size=(0.3, 0.0, 0.05))


def test_the_output_area_is_in_the_cameras_view_and_never_segmented(cell):
    cell.restore(HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(3, BOX, np.array([0.0, 0.0, 0.025, 0, 0, 0, 1.0])),
        HeapObject(4, BOX, np.array([0.1, 0.05, 0.025, 0, 0, 0, 1.0]))]))
    out = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3, place=PLACE)
    assert out.success, out.message
    area = cell.output
    params = cell.config.camera
    bin_T_sensor = matrix_from_pose(params.sensor_to_bin)
    # The camera sees the output area's world too: the placed box, over the tray.
    points, ids = cell.render()
    assert not np.any(ids == 3) and np.any(ids == 4)
    only_area, area_bodies, _ = camera.render_cloud_rgb(area.client, params)
    boxed = area_bodies == area.bodies[3]
    assert boxed.sum() > 100
    np.testing.assert_array_equal(points[boxed], only_area[boxed])
    seen = transform_points(bin_T_sensor, points[boxed].astype(np.float64))
    assert np.all(np.abs(seen[:, 1] - area.centre[1]) <= area.half[1] + 0.005)
    assert seen[:, 2].max() > 0.02          # the box, standing above the tray floor
    # Inside the bin the frame is the bin's world alone, bit for bit: the pixels the
    # output area changes all lie outside the bin's walls.
    alone, _, _ = camera.render_cloud_rgb(cell.client, params)
    same = (points == alone) | (np.isnan(points) & np.isnan(alone))
    changed = ~same.all(axis=-1)
    assert changed.sum() >= boxed.sum()
    where = transform_points(bin_T_sensor, points[changed].astype(np.float64))
    assert np.all((np.abs(where[:, 0]) > 0.2) | (np.abs(where[:, 1]) > 0.15))
    # The segmentation's bin crop keeps the output area out of the scene: the scene is
    # the bin's alone (box 4), and the output area's world alone segments to nothing.
    config = SegmentationConfig(bin_size=cell.config.bin.size,
                                sensor_to_bin=params.sensor_to_bin)
    objects, objects_alone = segment_cloud(points, config), segment_cloud(alone, config)
    assert objects and len(objects) == len(objects_alone)
    for a, b in zip(objects, objects_alone):
        np.testing.assert_array_equal(a.points, b.points)
    assert all(np.linalg.norm(o.centroid[:2] - [0.1, 0.05]) < 0.03 for o in objects)
    assert segment_cloud(only_area, config) == []


def _touching_boxes():
    xs = (-0.045, 0.0, 0.045)
    return HeapState(seed=5, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(i, BOX, np.array([x, 0.0, 0.025, 0, 0, 0, 1.0]))
        for i, x in enumerate(xs)])


def _grasp_middle(cell, place):
    cell.restore(_touching_boxes())
    heap.settle(cell.client, list(cell.bodies.values()), cell.config.heap,
                cell.config.bin.time_step)
    first = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 1,
                          place=place)
    after = cell.state()
    top = float(pybullet.getAABB(cell.bodies[0], physicsClientId=cell.client)[1][2])
    pose = after.objects[0].pose
    second = execute_grasp(cell, 'suction', [pose[0], pose[1], top], DOWN_X, 0.0, 0,
                           place=place)
    placed = {} if cell.output is None else cell.output.objects()
    return first, after, second, cell.state(), placed


def test_a_placed_grasp_leaves_the_bin_bit_identical_and_repeats_exactly(cell):
    plain = _grasp_middle(cell, None)
    placed = _grasp_middle(cell, PLACE)
    assert plain[0].success and placed[0].success and placed[0].placed_at is not None
    assert placed[2].success and placed[2].placed_at is not None, placed[2].message
    # The bin's world is stepped exactly as when the object is just taken out of it.
    for a, b in ((plain[1], placed[1]), (plain[3], placed[3])):
        assert [o.id for o in a.objects] == [o.id for o in b.objects]
        for oa, ob in zip(a.objects, b.objects):
            np.testing.assert_array_equal(oa.pose, ob.pose)
    assert plain[0].rise == placed[0].rise and plain[2].rise == placed[2].rise
    # Same state, same grasp, same numbers: outcome and resting poses in the tray.
    again = _grasp_middle(cell, PLACE)
    assert again[0] == placed[0] and again[2] == placed[2]
    assert sorted(again[4]) == sorted(placed[4]) == [0, 1]
    for obj_id in placed[4]:
        np.testing.assert_array_equal(again[4][obj_id], placed[4][obj_id])


def test_output_area_closes_its_world():
    area = OutputArea(PLACE, BinParams(), 0.6)
    client = area.client
    assert pybullet.isConnected(client)
    area.close()
    assert not pybullet.isConnected(client)
