"""Tests of push_planner.clearance: footprint translation until contact."""

import numpy as np
from numpy.testing import assert_allclose
from push_planner.clearance import (clearance_table, ray_entry, translation_clearance,
                                    wall_clearance)
from push_planner.policies import unit_directions
from push_planner.scene import check_footprint
from push_planner.synthetic import box_footprint, random_box_scene
import pytest
import shapely
from shapely import affinity

HALF = np.array([0.20, 0.15])
AXES = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def test_ray_entry_square():
    square = box_footprint([0.1, 0.0], [0.02, 0.02])
    entry = ray_entry(square, AXES)
    assert entry[0] == pytest.approx(0.08)
    assert np.isinf(entry[1:]).all()


def test_wall_clearance_of_box():
    box = box_footprint([0.1, 0.05], [0.02, 0.01])
    assert_allclose(wall_clearance(box, HALF, AXES), [0.08, 0.28, 0.09, 0.19])


def test_gap_between_boxes_and_walls():
    boxes = [box_footprint([-0.05, 0.0], [0.02, 0.02]),
             box_footprint([0.05, 0.0], [0.02, 0.02])]
    assert_allclose(translation_clearance(boxes, 0, HALF, AXES), [0.06, 0.13, 0.13, 0.13])
    assert_allclose(translation_clearance(boxes, 1, HALF, AXES), [0.13, 0.06, 0.13, 0.13])


def test_touching_boxes_block_only_towards_each_other():
    boxes = [box_footprint([-0.02, 0.0], [0.02, 0.02]),
             box_footprint([0.02, 0.0], [0.02, 0.02])]
    clearance = translation_clearance(boxes, 0, HALF, AXES)
    assert clearance[0] == 0.0
    assert_allclose(clearance[1:], [0.16, 0.13, 0.13])


def test_overlapping_boxes_block_towards_each_other_only():
    boxes = [box_footprint([-0.015, 0.0], [0.02, 0.02]),
             box_footprint([0.015, 0.0], [0.02, 0.02])]
    clearance = translation_clearance(boxes, 0, HALF, AXES)
    assert clearance[0] == 0.0
    assert clearance[1] == pytest.approx(0.165)


@pytest.mark.parametrize('seed', range(5))
def test_table_matches_per_object_and_shapely(seed):
    scene = random_box_scene(8, np.random.default_rng(seed))
    footprints = [o.footprint for o in scene.objects]
    directions = unit_directions(16)
    table = clearance_table(footprints, HALF, directions)
    bin_polygon = shapely.box(-0.2, -0.15, 0.2, 0.15)
    for i, footprint in enumerate(footprints):
        assert_allclose(table[i], translation_clearance(footprints, i, HALF, directions))
        others = shapely.union_all([shapely.Polygon(f) for j, f in enumerate(footprints)
                                    if j != i])
        polygon = shapely.Polygon(footprint)
        for d, distance in zip(directions, table[i]):
            before = affinity.translate(polygon, *(d * (distance - 1e-4)))
            after = affinity.translate(polygon, *(d * (distance + 1e-3)))
            assert not before.intersects(others)
            assert bin_polygon.contains(before)
            assert after.intersects(others) or not bin_polygon.contains(after)


def _disc(centre, radius, count=40):
    angles = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([np.cos(angles), np.sin(angles)]) * radius + centre


@pytest.mark.parametrize('footprints', [
    [box_footprint([-0.02, 0.0], [0.02, 0.02]), box_footprint([0.02, 0.0], [0.02, 0.02])],
    [box_footprint([-0.015, 0.0], [0.02, 0.02]), box_footprint([0.015, 0.0], [0.02, 0.02])],
    [box_footprint([0.0, 0.0], [0.03, 0.01], 0.4), box_footprint([0.05, 0.03], [0.02, 0.01], 1.1),
     _disc([-0.06, -0.02], 0.025)],
    [_disc([0.0, 0.0], 0.02), _disc([0.04, 0.0], 0.02, 17), _disc([0.02, 0.045], 0.015, 9)],
], ids=['touching', 'overlapping', 'rotated', 'many_vertices'])
def test_table_matches_minkowski_reference_on_contacts(footprints):
    footprints = [check_footprint(f) for f in footprints]
    directions = unit_directions(32)
    table = clearance_table(footprints, HALF, directions)
    for i in range(len(footprints)):
        assert_allclose(table[i], translation_clearance(footprints, i, HALF, directions),
                        atol=1e-9)


def test_table_in_small_chunks_is_the_same(monkeypatch):
    from push_planner import clearance
    scene = random_box_scene(9, np.random.default_rng(7))
    footprints = [o.footprint for o in scene.objects]
    directions = unit_directions(16)
    whole = clearance_table(footprints, HALF, directions)
    monkeypatch.setattr(clearance, '_MAX_ELEMENTS', 1)        # one pair per chunk
    assert_allclose(clearance_table(footprints, HALF, directions), whole)


@pytest.mark.parametrize('horizon', [0.0, 0.01, 0.05, 0.102])
def test_table_within_a_horizon_is_the_table_clipped(horizon):
    """Pairs whose boxes lie farther apart than the horizon are skipped: exactly the
    full table clipped at the horizon (finger_clearance asks for the push's reach)."""
    footprints = [o.footprint for o in random_box_scene(12, np.random.default_rng(8)).objects]
    directions = unit_directions(16)
    whole = clearance_table(footprints, HALF, directions)
    assert np.array_equal(clearance_table(footprints, HALF, directions, horizon),
                          np.minimum(whole, horizon))


def _random_hulls(rng, n):
    """Convex hulls of random point clouds, some slivers, one copy of another nudged
    (overlapping, as segmentation noise)."""
    from push_planner.scene import convex_hull_2d
    hulls = []
    while len(hulls) < n:
        centre, size = rng.uniform(-0.17, 0.17, 2), rng.uniform(0.002, 0.05)
        k = int(rng.integers(3, 40))
        if rng.random() < 0.15:
            pts = centre + np.outer(rng.normal(size=k), rng.normal(size=2)) * size
            pts = pts + rng.normal(size=(k, 2)) * 1e-4
        else:
            pts = centre + rng.normal(size=(k, 2)) * size * rng.uniform(0.2, 1.0, 2)
        hull = convex_hull_2d(pts)
        if len(hull) >= 3:
            hulls.append(hull)
    hulls[1] = hulls[0] + rng.normal(size=2) * 0.001
    return hulls


@pytest.mark.parametrize('seed', range(6))
def test_pairs_skipped_by_their_discs_bounds_change_no_entry(seed):
    """Only pairs that can be a row's nearest are run through SAT, on support vertices:
    the table every pair gives projecting every vertex, to the bit, with and without a
    horizon; and the Minkowski reference's."""
    rng = np.random.default_rng(seed)
    footprints = _random_hulls(rng, 20)
    directions = unit_directions(32)
    for h in (np.inf, 0.05):
        assert np.array_equal(clearance_table(footprints, HALF, directions, h),
                              clearance_table(footprints, HALF, directions, h, True))
    # Slivers are ill-conditioned: nanometres apart from the Minkowski reference.
    table = clearance_table(footprints, HALF, directions)
    for i in range(len(footprints)):
        assert_allclose(table[i], translation_clearance(footprints, i, HALF, directions),
                        atol=1e-7)


@pytest.mark.parametrize('seed', range(4))
def test_support_vertex_projections_are_every_vertexs_to_the_bit(seed):
    """SAT's projections looked up by normal angle (O(log k)) equal those of every
    vertex, on hulls, slivers, an overlapping copy, boxes with parallel edges (ties)."""
    from push_planner import clearance
    rng = np.random.default_rng(seed)
    footprints = _random_hulls(rng, 12) + [
        o.footprint for o in random_box_scene(8, np.random.default_rng(seed)).objects]
    vertices, normals, real = clearance._padded_normals(footprints)
    centres = np.array([f.mean(axis=0) for f in footprints])
    rows, cols = np.triu_indices(len(footprints), k=1)
    d = unit_directions(16)
    both = np.vstack([d, -d])
    support = clearance._support_table(footprints)
    fast = clearance._pair_entries(vertices, normals, real, centres, rows, cols, both, support)
    every = clearance._pair_entries(vertices, normals, real, centres, rows, cols, both)
    assert np.array_equal(fast, every)
    axes = np.concatenate([normals[rows], normals[cols]], axis=1)
    high, low = clearance._extents(vertices, support, rows, axes)
    project = np.einsum('pkj,paj->pak', vertices[rows], axes)
    assert np.array_equal(high, project.max(axis=2))
    assert np.array_equal(low, project.min(axis=2))


def _square(x, y, s=0.03):
    return np.array([[x, y], [x + s, y], [x + s, y + s], [x, y + s]], float)


@pytest.mark.parametrize('seed', range(5))
def test_flush_grazing_and_barely_overlapping_squares_keep_the_direct_table(
        seed, monkeypatch):
    """Squares on a grid touch flush, slide past each other's corners or overlap by
    less than the touching tolerance: exactly where disc bounds that touch or graze
    would cut a pair that binds (review). Non-unit directions and bounds computed a
    few pairs at a time give the same table too."""
    from push_planner import clearance
    rng = np.random.default_rng(seed)
    cells = rng.choice(36, size=int(rng.integers(6, 16)), replace=False)
    footprints = [_square(-0.09 + (c % 6) * 0.03, -0.09 + (c // 6) * 0.03) for c in cells]
    footprints.append(footprints[0] + [0.03 - 5e-10, 0.0])
    footprints.append(footprints[1] + [0.03, 0.05])
    directions = unit_directions(16)
    for d, h in ((directions, np.inf), (directions, 0.05), (directions * 2.5, np.inf)):
        assert np.array_equal(clearance_table(footprints, HALF, d, h),
                              clearance_table(footprints, HALF, d, h, True))
    whole = clearance_table(footprints, HALF, directions)
    monkeypatch.setattr(clearance, '_BOUND_CHUNK', 3)
    assert np.array_equal(clearance_table(footprints, HALF, directions), whole)
    # Flush neighbours block at 0 towards each other, a graze does not block.
    pair = clearance_table([_square(0, 0), _square(0.03, 0), _square(0.03, 0.03)], HALF,
                           np.array([[1.0, 0.0], [0.0, 1.0]]))
    assert pair[0, 0] == 0.0 and pair[1, 1] == 0.0 and pair[0, 1] == pytest.approx(0.12)


def test_a_clockwise_ring_gives_the_counter_clockwise_table():
    footprints = [o.footprint for o in random_box_scene(8, np.random.default_rng(3)).objects]
    directions = unit_directions(16)
    flipped = [f[::-1] if k % 2 else f for k, f in enumerate(footprints)]
    assert np.array_equal(clearance_table(flipped, HALF, directions),
                          clearance_table(footprints, HALF, directions))


def _voxel_hull(rng, centre):
    """The hull of a rotated 2 mm grid cloud: convex only to within rounding (flat and
    barely reflex vertices), as segmentation's hulls of voxelised clouds can be."""
    from push_planner.scene import convex_hull_2d
    nx, ny = rng.integers(5, 25, 2)
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny)), -1).reshape(-1, 2) * 0.002
    t = rng.uniform(0, np.pi)
    rotation = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    return convex_hull_2d((g - g.mean(0)) @ rotation.T + centre)


def test_rings_convex_only_to_within_rounding_keep_the_direct_table():
    """Where the support vertex may not be the highest (flat or barely reflex vertices,
    a vertex duplicated a picometre along its edge, a collinear midpoint, a tiny
    clockwise ring far from the origin), every vertex is projected: the direct table
    to the bit (review)."""
    rng = np.random.default_rng(0)
    directions = unit_directions(16)
    for _ in range(300):
        pair = [_voxel_hull(rng, [0.0, 0.0]), _voxel_hull(rng, rng.uniform(-0.1, 0.1, 2))]
        assert np.array_equal(clearance_table(pair, HALF, directions),
                              clearance_table(pair, HALF, directions, every_pair=True))
    square = box_footprint([0.0, 0.0], [0.04, 0.04])
    duplicated = np.insert(square, 1, square[0] + (square[1] - square[0]) * 1e-12 / 0.04, 0)
    midpoint = np.insert(square, 1, 0.5 * (square[0] + square[1]), 0)
    angles = np.linspace(0, 2 * np.pi, 11, endpoint=False)[::-1]   # clockwise
    far = 1000.0 + 17e-6 * np.column_stack([np.cos(angles), np.sin(angles)])
    for ring, other, half in ((duplicated, square + [0.07, 0.01], HALF),
                              (midpoint, square + [0.05, 0.06], HALF),
                              (far, far + [4e-5, 0.0], np.array([2000.0, 2000.0]))):
        scene = [ring, other]
        assert np.array_equal(clearance_table(scene, half, directions),
                              clearance_table(scene, half, directions, every_pair=True))
