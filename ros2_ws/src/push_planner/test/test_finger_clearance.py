"""Tests of finger_clearance (push_planner.clearance): gaps, scores and the policy."""

import numpy as np
from numpy.testing import assert_allclose
from push_planner.candidates import PlanContext, PushPlan, unit_directions
from push_planner.clearance import (clearance_candidates, clearance_scores,
                                    clearance_scores_reference, clearance_table,
                                    FINGER_CLEARANCE, footprint_gaps)
from push_planner.policies import plan_push
from push_planner.scene import BinGeometry, PlannerConfig, Scene, SceneObject
from push_planner.synthetic import random_box_scene
import pytest
import shapely

HALF = np.array([0.20, 0.15])
CONFIG = PlannerConfig()


def box(obj_id, x, y, half=0.02):
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return SceneObject(id=obj_id, centroid=[x, y, 0.02], footprint=corners + [x, y],
                       height=0.04)


def test_footprint_gaps_by_hand():
    a, b = box(0, 0.0, 0.0), box(1, 0.05, 0.0)      # 10 mm apart
    c = box(2, -0.17, 0.0)                          # 10 mm from the -x wall
    gaps = footprint_gaps([a.footprint, b.footprint, c.footprint], HALF)
    assert_allclose(gaps, [0.01, 0.01, 0.01], atol=1e-6)  # float32 hulls
    assert footprint_gaps([a.footprint], HALF) == pytest.approx([0.13], abs=1e-6)


@pytest.mark.parametrize('seed', range(3))
def test_footprint_gaps_match_shapely(seed):
    footprints = [o.footprint for o in random_box_scene(7, np.random.default_rng(seed)).objects]
    walls = shapely.box(-HALF[0], -HALF[1], HALF[0], HALF[1]).exterior
    polygons = [shapely.Polygon(f) for f in footprints]
    expected = [min([walls.distance(p)] + [p.distance(q) for q in polygons if q is not p])
                for p in polygons]
    assert_allclose(footprint_gaps(footprints, HALF), expected, atol=1e-9)


def test_clearance_scores_by_hand():
    # Two touching 40 mm boxes far from the walls: gaps 0 and 0 before. Moving box 0
    # by 15 mm away (-x) frees 15 mm for both; by 30 mm, the cap of 20 mm each. Moving
    # it 30 mm along +y leaves 10 mm of their sides side by side: still touching.
    footprints = [box(0, 0.0, 0.0).footprint, box(1, 0.04, 0.0).footprint]
    directions = np.array([[-1.0, 0.0], [0.0, 1.0]])
    travel = np.array([[0.015, 0.03], [0.0, 0.0]])
    scores = clearance_scores(footprints, HALF, directions, travel)
    assert_allclose(scores, [[0.03, 0.0], [0.0, 0.0]], atol=1e-6)
    far = clearance_scores(footprints, HALF, directions, np.array([[0.03, 0.0], [0.0, 0.0]]))
    assert far[0, 0] == pytest.approx(2 * FINGER_CLEARANCE, abs=1e-6)


@pytest.mark.parametrize('count, seed', [(1, 0), (2, 1), (3, 2), (9, 3), (16, 4)])
def test_clearance_scores_are_the_direct_computation(count, seed):
    """Distances once, row i per moved object, far pairs skipped under the cap: the
    same scores, to the bit, as recomputing every gap of every moved scene."""
    scene = random_box_scene(count, np.random.default_rng(seed), max_tries=50000)
    footprints = [o.footprint for o in scene.objects]
    directions = unit_directions(CONFIG.n_directions)
    room = clearance_table(footprints, HALF, directions)
    travel = np.clip(np.minimum(room - 0.002, 0.095), 0.0, None)
    for cap in (FINGER_CLEARANCE, 0.05):
        assert np.array_equal(clearance_scores(footprints, HALF, directions, travel, cap),
                              clearance_scores_reference(footprints, HALF, directions,
                                                         travel, cap))


def test_clearance_scores_on_grids_a_cap_apart_and_overlapping_hulls():
    """Grids of boxes whose gaps are the cap (a polygon distance may come out a few ulps
    below the boxes' one) and overlapping hulls: the reference's scores to the bit
    (GEOS distances are not symmetric to the last bit: both call them alike)."""
    from push_planner.scene import convex_hull_2d
    from push_planner.synthetic import box_footprint
    directions = unit_directions(CONFIG.n_directions)
    rng = np.random.default_rng(5)
    for trial in range(240):
        n = int(rng.integers(2, 8))
        if trial % 2 == 0:
            step, half, angle = (float(rng.choice(v)) for v in
                                 ([0.04, 0.045, 0.05, 0.06], [0.01, 0.015, 0.02],
                                  [0.0, np.pi / 8, np.pi / 4]))
            footprints = [box_footprint(np.array([-0.15 + step * (k % 5),
                                                  -0.1 + step * (k // 5)]),
                                        np.array([half, half]), angle) for k in range(n)]
        else:
            footprints = [convex_hull_2d(c + rng.normal(0.0, 0.01, (30, 2)))
                          for c in rng.uniform(-0.12, 0.12, (n, 2))]
        room = clearance_table(footprints, HALF, directions)
        travel = np.clip(np.minimum(room - 0.002, 0.095), 0.0, None)
        assert np.array_equal(clearance_scores(footprints, HALF, directions, travel),
                              clearance_scores_reference(footprints, HALF, directions,
                                                         travel)), trial


def test_separates_two_touching_boxes_without_shoving_them_into_a_third():
    # 0 and 1 touch; 2 is 20 mm beyond 1. Before: gaps 0, 0, 20 mm (capped sum 20 mm).
    scene = Scene((box(0, 0.0, 0.0), box(1, 0.04, 0.0), box(2, 0.10, 0.0)),
                  BinGeometry((0.40, 0.30, 0.10)))
    push = plan_push(scene, 'finger_clearance', CONFIG, np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'finger_clearance'
    # The most a push can gain: every object ends with the full 20 mm, 3 x 20 - 20 mm.
    assert push.score == pytest.approx(3 * FINGER_CLEARANCE - FINGER_CLEARANCE, abs=1e-6)
    # Moving box 2 cannot part the touching pair: none of its pushes gains anything.
    _, scores, travel, _ = clearance_candidates(PlanContext(scene, CONFIG))
    scores = scores.reshape(travel.shape)
    assert scores[2].max() <= 1e-9
    # Boxes 0 and 1 both reach the maximum; ties go to the larger travel (all 95 mm,
    # the push length less the approach), then to candidate order (object-major,
    # directions from +x counter-clockwise): box 0's first best direction is +y.
    assert scores[0].max() == pytest.approx(push.score) == pytest.approx(scores[1].max())
    assert push.object_id == 0
    assert_allclose(push.direction, [0.0, 1.0], atol=1e-9)
    travel_0 = np.linalg.norm(push.end[:2] - push.start[:2]) - CONFIG.approach_clearance
    assert travel_0 == pytest.approx(CONFIG.push_length - CONFIG.approach_clearance)
    after = [o.footprint + (push.direction * travel_0 if o.id == push.object_id else 0.0)
             for o in scene.objects]
    gained = footprint_gaps(after, scene.bin.half_extents)
    assert np.all(gained >= FINGER_CLEARANCE - 1e-6)      # nothing was shoved into contact


def test_candidates_stop_two_millimetres_short_of_contact():
    scene = Scene((box(0, 0.0, 0.0), box(1, 0.07, 0.0)), BinGeometry((0.40, 0.30, 0.10)))
    candidates, _, travel, room = clearance_candidates(PlanContext(scene, CONFIG))
    k = int(np.argmax(unit_directions(CONFIG.n_directions) @ [1.0, 0.0]))
    assert room[0, k] == pytest.approx(0.03, abs=1e-6)          # 30 mm to box 1
    assert travel[0, k] == pytest.approx(0.028, abs=1e-6)
    length = np.linalg.norm(candidates.ends[k] - candidates.starts[k])
    assert length == pytest.approx(CONFIG.approach_clearance + 0.028, abs=1e-6)
