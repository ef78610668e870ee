"""Tests of push_planner.scene: the dataclasses and their validators."""

import numpy as np
from numpy.testing import assert_allclose
from push_planner.scene import (BinGeometry, check_footprint,
                                object_from_mesh, PlannerConfig, polygon_area,
                                PusherGeometry, Scene, SceneObject, simplify_convex)
import pytest
import shapely
import trimesh

SQUARE = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])


def square_object(object_id=0, x=0.0, y=0.0, height=0.04):
    return SceneObject(object_id, [x, y, height / 2], SQUARE + [x, y], height)


def test_simplify_convex_keeps_within_tolerance_and_inside():
    angles = np.linspace(0.0, 2 * np.pi, 120, endpoint=False)
    circle = check_footprint(0.03 * np.column_stack([np.cos(angles), np.sin(angles)]))
    coarse = simplify_convex(circle, 0.001)
    assert 6 <= len(coarse) < 30
    assert polygon_area(coarse) <= polygon_area(circle)
    # Every original vertex within 1 mm of the simplified polygon.
    ring = shapely.Polygon(coarse).exterior
    assert max(ring.distance(shapely.Point(p)) for p in circle) <= 0.001 + 1e-9
    assert simplify_convex(circle, 0.0) is circle


def test_footprint_is_counter_clockwise_hull_of_any_order():
    clockwise = SQUARE[::-1]
    shuffled = np.vstack([clockwise, [[0.0, 0.0]]])  # an interior point is dropped
    hull = check_footprint(shuffled)
    assert hull.shape == (4, 2)
    assert polygon_area(hull) == pytest.approx(0.04 * 0.04, rel=1e-6)


@pytest.mark.parametrize('footprint, match', [
    (np.zeros((2, 2)), r'shape \(k, 2\) with k >= 3, got shape \(2, 2\)'),
    (np.zeros((4, 3)), r'shape \(k, 2\) with k >= 3, got shape \(4, 3\)'),
    ([[0, 0], [0.01, 0.01], [0.02, 0.02]], 'non-degenerate'),
    ([[0, 0], [0.01, np.nan], [0.02, 0.0]], 'finite footprint vertices'),
])
def test_bad_footprints_raise(footprint, match):
    with pytest.raises(ValueError, match=match):
        check_footprint(footprint)


def test_object_nan_centroid_names_the_object():
    with pytest.raises(ValueError, match=r'expected finite object 7 centroid, got \[nan'):
        SceneObject(7, [np.nan, 0.0, 0.01], SQUARE, 0.02)


def test_object_degenerate_footprint_names_the_object():
    with pytest.raises(ValueError, match='object 3 footprint with area'):
        SceneObject(3, [0, 0, 0.01], [[0, 0], [0.1, 0], [0.2, 0]], 0.02)


@pytest.mark.parametrize('kwargs, match', [
    ({'height': -0.01}, r'object 0 height >= 0, got -0.01'),
    ({'pose': np.eye(3)}, r'pose as finite \(4, 4\) or \(7,\)'),
    ({'pose': [0, 0, 0, 0, 0, np.nan, 1]}, r'pose as finite'),
    ({'points': np.zeros((5, 2))}, r'points of shape \(n, 3\), got \(5, 2\)'),
])
def test_object_bad_fields(kwargs, match):
    fields = dict(id=0, centroid=[0, 0, 0.01], footprint=SQUARE, height=0.02)
    fields.update(kwargs)
    with pytest.raises(ValueError, match=match):
        SceneObject(**fields)


def test_scene_rejects_empty_duplicates_and_outside():
    with pytest.raises(ValueError, match='at least one object in the scene, got 0'):
        Scene(())
    with pytest.raises(ValueError, match='unique object ids, got id 1 twice'):
        Scene((square_object(1), square_object(1, x=0.1)))
    with pytest.raises(ValueError, match='object 2 centroid inside the bin.*outside the bin'):
        Scene((SceneObject(2, [0.5, 0.0, 0.02], SQUARE + [0.5, 0], 0.04),))
    with pytest.raises(ValueError, match='object 4 footprint inside the bin.*0.030 m past'):
        Scene((SceneObject(4, [0.19, 0.0, 0.02], SQUARE + [0.21, 0], 0.04),))
    with pytest.raises(ValueError, match='expected SceneObject entries, got dict'):
        Scene(({'id': 0},))


def test_scene_accepts_tall_objects_and_rejects_below_floor():
    tall = SceneObject(0, [0.0, 0.0, 0.125], SQUARE, 0.25)     # a bottle above the walls
    assert Scene((tall,)).objects[0].height == 0.25
    with pytest.raises(ValueError, match='object 1 centroid inside the bin.*z >= 0'):
        Scene((SceneObject(1, [0.0, 0.0, -0.05], SQUARE, 0.02),))


def test_scene_accepts_footprint_within_tolerance_of_wall():
    scene = Scene((SceneObject(0, [0.18, 0.0, 0.02], SQUARE + [0.185, 0], 0.04),))
    assert scene.ids == [0]
    assert_allclose(scene.centroids_xy, [[0.18, 0.0]])


@pytest.mark.parametrize('size', [(0.4, 0.3), (0.4, -0.3, 0.1), (0.4, np.nan, 0.1)])
def test_bad_bin_size(size):
    with pytest.raises(ValueError, match='expected bin_size as 3 positive lengths'):
        BinGeometry(size)


def test_bin_half_extents_default_is_conventions_bin():
    assert_allclose(BinGeometry().half_extents, [0.20, 0.15])
    assert BinGeometry().size == (0.40, 0.30, 0.10)


def test_pusher_defaults_and_validation():
    pusher = PusherGeometry()
    assert (pusher.depth, pusher.width, pusher.height) == (0.02, 0.02, 0.05)
    with pytest.raises(ValueError, match='expected pusher width > 0, got 0'):
        PusherGeometry(width=0)


@pytest.mark.parametrize('kwargs, match', [
    ({'push_length': 0.0}, 'expected push_length > 0, got 0.0'),
    ({'push_height': -1.0}, 'expected push_height >= 0, got -1.0'),
    ({'n_directions': 0}, 'expected integer n_directions >= 1, got 0'),
    ({'n_directions': 2.5}, 'expected integer n_directions >= 1, got 2.5'),
    ({'collision_backend': 'bullet'}, "collision_backend one of .*got 'bullet'"),
    ({'pusher': (0.02, 0.02, 0.05)}, 'expected pusher as PusherGeometry'),
    ({'free_space_weight': float('nan')}, 'expected free_space_weight >= 0, got nan'),
])
def test_bad_config(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PlannerConfig(**kwargs)


def test_object_from_mesh_uses_mass_centre_hull_and_top():
    mesh = trimesh.creation.box(extents=(0.06, 0.04, 0.03))
    mesh.apply_translation((0.05, -0.02, 0.015))
    obj = object_from_mesh(5, mesh)
    assert obj.id == 5 and obj.mesh is mesh
    assert_allclose(obj.centroid, [0.05, -0.02, 0.015], atol=1e-12)
    assert obj.height == pytest.approx(0.03)
    assert polygon_area(obj.footprint) == pytest.approx(0.06 * 0.04, rel=1e-6)
