"""The shared scene validation: every refusal, with its message, and what passes."""

import numpy as np
from push_core.scene_check import (CENTROID_TOLERANCE, check_footprint_ring, check_scene,
                                   check_scene_age, convex_hull, distance_outside_convex,
                                   first_self_intersection, is_convex_ring, MAX_CLOCK_SKEW,
                                   MAX_NONCONVEX_VERTICES, ObjectData, SceneData,
                                   SceneLimits)
import pytest

BIN = (0.40, 0.30, 0.10)
SQUARE = np.array([[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], [-0.01, 0.01]])


def _obj(oid=0, xy=(0.0, 0.0), footprint=SQUARE, height=0.03, num_points=100, points=None,
         z=0.015):
    fp = np.asarray(footprint, dtype=np.float64) + np.asarray(xy)
    return ObjectData(oid, np.array([xy[0], xy[1], z]), fp, height, num_points, points)


def _check(*objects, limits=SceneLimits()):
    check_scene(SceneData(tuple(objects)), BIN, limits)


def test_valid_scenes_pass():
    _check(_obj(0), _obj(1, (0.1, 0.05)), _obj(2, (-0.185, 0.135)))   # corner: inside
    # Clockwise, closed (first vertex repeated), collinear extra vertex, duplicates.
    ring = np.array([[-0.01, 0.01], [0.0, 0.01], [0.01, 0.01], [0.01, 0.01], [0.01, -0.01],
                     [-0.01, -0.01], [-0.01, 0.01]])
    _check(_obj(3, footprint=ring))
    concave = np.array([[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], [0.0, 0.0],
                        [-0.01, 0.01]])
    _check(_obj(4, footprint=concave))                                 # simple, not convex
    pts = np.array([[0.0, 0.0, 0.03], [0.005, 0.0, 0.03]])
    _check(_obj(5, points=pts, num_points=2))
    # Points a little off a hand-made footprint or above the height; height 0 = the top.
    near = np.array([[0.018, -0.015, 0.035], [0.0, 0.0, -0.005]])
    _check(_obj(6, points=near, num_points=2))
    _check(_obj(7, points=np.array([[0.0, 0.0, 0.5]]), height=0.0, num_points=1))


@pytest.mark.parametrize('objects, match', [
    ([_obj(0), _obj(0, (0.1, 0.0))], 'expected unique object ids, got id 0 twice'),
    ([_obj(1, (0.5, 0.0))], r'expected object 1 centroid inside the bin interior .*outside'),
    ([_obj(1, (0.0, 0.0), z=-0.05)], 'expected object 1 centroid inside the bin interior'),
    ([_obj(2, (0.19, 0.0), footprint=SQUARE * 3)],
     r'expected object 2 footprint inside the bin \(tolerance 0.01 m\), got it 0.020 m'),
    ([_obj(3, points=np.array([[0.0, 0.0, 0.02], [0.5, 0.0, 0.02]]))],
     'expected object 3 points inside the bin'),
    ([_obj(3, points=np.array([[0.0, np.nan, 0.02]]))], 'expected finite points of object 3'),
    ([_obj(4, height=float('nan'))], 'expected finite object 4 height >= 0, got nan'),
    ([_obj(4, height=-0.01)], 'expected finite object 4 height >= 0, got -0.01'),
    ([ObjectData(5, np.array([np.nan, 0, 0]), SQUARE, 0.03)],
     r'expected finite object 5 centroid, got \[nan'),
    ([_obj(6, footprint=SQUARE[:2])],
     r'expected object 6 footprint of shape \(k, 2\) with k >= 3, got shape \(2, 2\)'),
    ([_obj(6, footprint=np.zeros((0, 2)))], 'expected object 6 footprint of shape'),
    ([_obj(7, footprint=[[0, 0], [np.inf, 0], [0, 0.01]])],
     'expected finite object 7 footprint vertices, got 1 NaN/inf'),
    ([_obj(8, footprint=[[0, 0], [0, 0], [0.01, 0.0], [0.01, 0.0]])],
     'expected object 8 footprint with at least 3 distinct vertices, got 2'),
    ([_obj(9, footprint=[[-0.01, 0.0], [0.0, 0.0], [0.01, 0.0]])],
     r'expected object 9 footprint with area >= 1e-08 m\^2 \(non-degenerate\), got area 0'),
    ([_obj(10, footprint=SQUARE[[0, 2, 1, 3]])],
     r'expected a simple object 10 footprint polygon, got a self-intersecting ring'),
    ([_obj(12, points=np.array([[0.0, 0.0, 0.02], [0.15, 0.0, 0.02]]))],
     r'expected object 12 points within its footprint \(tolerance 0.01 m\), got one 0.140 '
     r'm outside the bounding box of its footprint'),
    ([_obj(12, points=np.array([[0.0, -0.03, 0.02]]))], 'got one 0.020 m outside'),
    ([_obj(13, points=np.array([[0.0, 0.0, 0.05]]))],
     r'expected object 13 points at most its height 0.030 m \(tolerance 0.01 m\), got one '
     r'at z = 0.050 m'),
    ([_obj(14, points=np.array([[0.0, 0.0, -0.02]]))],
     r'expected object 14 points above the floor \(tolerance 0.01 m\), got one at '
     r'z = -0.020 m'),
    ([ObjectData(11, np.array([0.05, 0.0, 0.01]), SQUARE, 0.03)],
     r'expected object 11 centroid inside its own footprint \(tolerance 0.002 m\), got it '
     r'0.0400 m outside'),
])
def test_bad_scenes_are_refused_with_a_named_reason(objects, match):
    with pytest.raises(ValueError, match=match):
        _check(*objects)


def test_limits():
    limits = SceneLimits(max_objects=2, max_points=250, max_footprint_vertices=8)
    _check(_obj(0), _obj(1, (0.1, 0.0)), limits=limits)
    with pytest.raises(ValueError, match='expected at most max_objects = 2 objects in the '
                                         'scene, got 3'):
        _check(_obj(0), _obj(1, (0.1, 0.0)), _obj(2, (-0.1, 0.0)), limits=limits)
    with pytest.raises(ValueError, match='expected at most max_points = 250 points in all '
                                         'objects together, got 300'):
        _check(_obj(0, num_points=150), _obj(1, (0.1, 0.0), num_points=150), limits=limits)
    circle = 0.01 * np.column_stack([np.cos(np.arange(9) * 0.7), np.sin(np.arange(9) * 0.7)])
    with pytest.raises(ValueError, match='expected object 0 footprint of at most 8 vertices, '
                                         'got 9'):
        _check(_obj(0, footprint=circle), limits=limits)
    # The default: 1,000 vertices (segmentation's hulls have 10 to 200; the planner's
    # exact clearances cost the square of them).
    angles = np.linspace(0.0, 2 * np.pi, 1001, endpoint=False)
    ring = 0.01 * np.column_stack([np.cos(angles), np.sin(angles)])
    _check(_obj(0, footprint=ring[:1000]))
    with pytest.raises(ValueError, match='expected object 0 footprint of at most 1000 '
                                         'vertices, got 1001'):
        _check(_obj(0, footprint=ring))


def test_centroid_tolerance_is_the_documented_one():
    inside = ObjectData(0, np.array([0.01 + 0.9 * CENTROID_TOLERANCE, 0.0, 0.01]), SQUARE,
                        0.03)
    _check(inside)
    outside = ObjectData(0, np.array([0.01 + 1.1 * CENTROID_TOLERANCE, 0.0, 0.01]), SQUARE,
                         0.03)
    with pytest.raises(ValueError, match='centroid inside its own footprint'):
        _check(outside)


def test_convexity_and_self_intersection_agree_on_random_rings():
    rng = np.random.default_rng(3)
    for _ in range(200):
        k = int(rng.integers(3, 12))
        ring = rng.random((k, 2))
        crossing = first_self_intersection(ring)
        if is_convex_ring(ring):
            assert crossing is None                 # a convex ring never crosses itself
        hull = convex_hull(ring)
        assert is_convex_ring(hull)
        if crossing is None:
            check_footprint_ring(ring)              # simple rings pass
        else:
            with pytest.raises(ValueError, match='self-intersecting'):
                check_footprint_ring(ring)
    star = 0.01 * np.array([[np.cos(a), np.sin(a)] for a in np.arange(5) * 4 * np.pi / 5])
    assert not is_convex_ring(star) and first_self_intersection(star) is not None
    doubled_back = np.array([[0.0, 0.0], [0.02, 0.0], [0.01, 0.0], [0.01, 0.01]])
    assert first_self_intersection(doubled_back) is not None


def test_large_convex_rings_are_cheap_and_large_nonconvex_ones_refused():
    angles = np.linspace(0.0, 2 * np.pi, 5000, endpoint=False)
    circle = 0.05 * np.column_stack([np.cos(angles), np.sin(angles)])
    assert len(check_footprint_ring(circle)) == 5000
    wavy = circle * (1.0 + 0.1 * np.cos(7 * angles))[:, None]
    with pytest.raises(ValueError, match=f'non-convex one of at most '
                                         f'{MAX_NONCONVEX_VERTICES} vertices'):
        check_footprint_ring(wavy)


def test_distance_outside_convex():
    hull = convex_hull(SQUARE)
    assert distance_outside_convex(hull, np.array([0.0, 0.0])) == 0.0
    assert distance_outside_convex(hull, np.array([0.03, 0.0])) == pytest.approx(0.02)
    assert distance_outside_convex(hull, np.array([0.02, 0.02])) == pytest.approx(
        np.hypot(0.01, 0.01))


def test_scene_age():
    second = 10**9
    assert check_scene_age(100 * second, 101 * second, 2.0) == pytest.approx(1.0)
    assert check_scene_age(100 * second, 100 * second - second // 10, 2.0) == 0.0   # skew
    with pytest.raises(ValueError, match=r'at most max_scene_age = 2 s old, got one 21.300 s'):
        check_scene_age(100 * second, 121 * second + 3 * second // 10, 2.0)
    with pytest.raises(ValueError, match='got header.stamp 0 \\(its age is unknown\\)'):
        check_scene_age(0, 100 * second, 2.0)
    ahead = int((MAX_CLOCK_SKEW + 1.0) * second)
    with pytest.raises(ValueError, match='stamped 1.500 s in the future'):
        check_scene_age(100 * second + ahead, 100 * second, 2.0)


def test_a_cloud_stamped_zero_or_in_the_future_is_not_segmented():
    from push_core.scene_check import cloud_stamp_problem, MAX_CLOCK_SKEW
    second = 10 ** 9
    assert cloud_stamp_problem(100 * second, 101 * second) == ''     # a past frame
    assert cloud_stamp_problem(int((101 + 0.9 * MAX_CLOCK_SKEW) * second), 101 * second) == ''
    assert 'stamped 0' in cloud_stamp_problem(0, 101 * second)
    assert 'stamped 5.000 s in the future' in cloud_stamp_problem(106 * second, 101 * second)
