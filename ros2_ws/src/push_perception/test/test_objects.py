"""push_perception.objects: centroid, footprint, height."""

from fractions import Fraction

import numpy as np
from numpy.testing import assert_allclose
from push_core.scene_check import check_footprint_ring, MIN_FOOTPRINT_AREA, polygon_area
from push_perception.objects import (footprint_from_points, objects_from_labels,
                                     thin_footprint, THIN_FOOTPRINT_HALF_WIDTH)
import pytest
from scipy.spatial import ConvexHull, QhullError
from shapely.geometry import MultiPoint, Polygon


def test_footprint_is_the_convex_hull_ccw():
    rng = np.random.default_rng(0)
    for _ in range(10):
        pts = rng.normal(size=(200, 3))
        hull = footprint_from_points(pts)
        ref = MultiPoint([tuple(p) for p in pts[:, :2]]).convex_hull
        assert Polygon(hull).equals_exact(ref, 1e-9) or Polygon(hull).equals(ref)
        assert Polygon(hull).exterior.is_ccw


def test_footprint_degenerate_inputs():
    assert footprint_from_points(np.zeros((0, 3))).shape == (0, 2)
    assert_allclose(footprint_from_points([[1, 2, 3]]), [[1, 2]])
    assert_allclose(footprint_from_points([[1, 2, 0]] * 5), [[1, 2]])
    # Collinear (also many points, vertical stacks): the two ends.
    line = np.column_stack([np.linspace(0, 1, 100), np.linspace(0, 2, 100), np.zeros(100)])
    ends = footprint_from_points(line)
    assert sorted(map(tuple, ends.round(9))) == [(0, 0), (1, 2)]
    column = np.column_stack([np.zeros(10), np.zeros(10), np.linspace(0, 1, 10)])
    assert_allclose(footprint_from_points(column), [[0, 0]])
    assert footprint_from_points([[0, 0, 0], [1, 0, 0], [2, 0, 0]]).shape == (2, 2)
    with pytest.raises(ValueError, match=r'expected \(n, 2\) or \(n, 3\) points'):
        footprint_from_points(np.zeros((3, 4)))


def test_objects_from_labels():
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 0.05, (30, 3))
    b = rng.uniform(0.1, 0.15, (20, 3))
    noise = rng.uniform(0.3, 0.4, (5, 3))
    pts = np.vstack([b, noise, a])
    labels = np.r_[np.ones(20, int), -np.ones(5, int), np.zeros(30, int)]
    objs = objects_from_labels(pts, labels)
    assert [o.id for o in objs] == [0, 1]
    assert_allclose(objs[0].centroid, a.mean(axis=0))
    assert_allclose(objs[1].centroid, b.mean(axis=0))
    assert objs[0].height == pytest.approx(a[:, 2].max(), abs=1e-7)
    assert objs[0].points.shape == (30, 3) and objs[0].points.dtype == np.float32
    assert objects_from_labels(pts, -np.ones(55, int)) == []
    one = objects_from_labels([[0.1, 0.2, 0.3]], [0])
    w = THIN_FOOTPRINT_HALF_WIDTH
    assert_allclose(np.sort(one[0].footprint, axis=0),
                    [[0.1 - w, 0.2 - w], [0.1 - w, 0.2 - w], [0.1 + w, 0.2 + w],
                     [0.1 + w, 0.2 + w]], atol=1e-12)
    with pytest.raises(ValueError, match=r'expected labels of shape \(55,\)'):
        objects_from_labels(pts, labels[:-1])


def test_degenerate_clusters_get_a_thin_footprint_the_scene_check_accepts():
    """A cluster on a segment or a point (a thin edge, one scan line) stays an object:
    its footprint is the thin rectangle around it, never the 1- or 2-vertex ring that
    made planner and grasp quality refuse the whole scene."""
    w = THIN_FOOTPRINT_HALF_WIDTH
    line = np.column_stack([np.linspace(-0.05, 0.03, 40), np.linspace(0.01, 0.07, 40),
                            np.linspace(0.0, 0.02, 40)]).astype(np.float32)
    column = np.tile(np.float32([[0.02, -0.04, 0.0]]), (25, 1))
    column[:, 2] = np.linspace(0.0, 0.03, 25)
    nearly = np.float32([[0.0, 0.0, 0.01], [0.1, 0.0, 0.01], [0.05, 1e-8, 0.01]])
    pts = np.vstack([line, column, nearly])
    labels = np.r_[np.zeros(40, int), np.ones(25, int), np.full(3, 2)]
    objs = objects_from_labels(pts, labels)
    for obj in objs:
        hull = check_footprint_ring(obj.footprint)  # raises on a degenerate ring
        assert polygon_area(hull) >= MIN_FOOTPRINT_AREA
        assert polygon_area(obj.footprint) > 0  # counter-clockwise
        # Every point (and so the centroid) lies within the rectangle.
        xy = obj.points[:, :2].astype(np.float64)
        a, b = hull, np.roll(hull, -1, axis=0)
        cross = ((b[:, 0] - a[:, 0]) * (xy[:, None, 1] - a[:, 1])
                 - (b[:, 1] - a[:, 1]) * (xy[:, None, 0] - a[:, 0]))
        assert (cross >= -1e-12).all()
    length = np.hypot(0.08, 0.06)
    assert polygon_area(objs[0].footprint) == pytest.approx((length + 2 * w) * 2 * w)
    assert polygon_area(objs[1].footprint) == pytest.approx((2 * w) ** 2)
    assert polygon_area(objs[2].footprint) == pytest.approx((0.1 + 2 * w) * 2 * w, rel=1e-3)
    # A proper hull is kept as it is.
    square = np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]])
    assert thin_footprint(square) is not None
    assert_allclose(thin_footprint(square), square)
    with pytest.raises(ValueError, match=r'expected \(k >= 1, 2\) footprint'):
        thin_footprint(np.zeros((0, 2)))
    with pytest.raises(ValueError, match='expected a finite footprint'):
        thin_footprint([[0.0, np.nan]])


def test_footprint_exact_on_dense_grids_and_random_clouds():
    """The O(n) candidate filter before qhull must not change the hull."""
    rng = np.random.default_rng(3)
    for k in range(100):
        if k % 2:
            p = rng.normal(size=(int(rng.integers(64, 4000)), 2)) * rng.uniform(0.01, 1, 2)
        else:  # a dense pixel-like grid, rotated, with holes: most cells are dominated
            g = np.stack(np.meshgrid(np.arange(60), np.arange(40)), -1).reshape(-1, 2) * 1e-3
            g = g[rng.random(len(g)) > 0.05]
            a = rng.uniform(0, np.pi)
            p = g @ np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        ref = {tuple(v) for v in p[ConvexHull(p).vertices]}
        assert {tuple(v) for v in footprint_from_points(p)} == ref


def _exact_hull(points):
    """Hull vertices in exact rational arithmetic (monotone chain; collinear dropped).

    Points more than a nanometre inside qhull's float hull (every facet line) are
    interior in exact arithmetic too (qhull's error at these scales is ~1e-15 m), so
    only the others go through the exact chain."""
    pts64 = np.unique(np.asarray(points, dtype=np.float64), axis=0)
    if len(pts64) > 50:
        try:
            eq = ConvexHull(pts64).equations
            pts64 = pts64[(pts64 @ eq[:, :2].T + eq[:, 2]).max(axis=1) > -1e-9]
        except QhullError:
            pass
    pts = sorted({(Fraction(float(x)), Fraction(float(y))) for x, y in pts64})

    def chain(seq):
        out = []
        for p in seq:  # a test oracle: a loop over points is fine here
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]
    return {(float(x), float(y)) for x, y in chain(pts) + chain(pts[::-1])}


def test_float32_footprint_is_the_exact_hull():
    """float32 points (the pipeline's) take OpenCV's integer hull where it is exact and
    qhull elsewhere: the exact hull's vertices, counter-clockwise, on axis-aligned and
    rotated dense grids (collinear runs), random clouds, duplicates, across the axes."""
    rng = np.random.default_rng(4)
    for k in range(40):
        if k % 4 < 2:
            g = np.stack(np.meshgrid(np.arange(30), np.arange(24)), -1).reshape(-1, 2) * 5e-4
            a = rng.uniform(0, np.pi) if k % 4 else 0.0
            p = g[rng.random(len(g)) > 0.1] @ np.array([[np.cos(a), -np.sin(a)],
                                                       [np.sin(a), np.cos(a)]])
        elif k % 4 == 2:
            p = rng.normal(size=(int(rng.integers(3, 1000)), 2)) * rng.uniform(0.005, 0.1, 2)
        else:  # few points, repeated
            p = np.repeat(rng.uniform(-0.1, 0.1, (int(rng.integers(3, 12)), 2)), 3, axis=0)
        p = (p + rng.uniform(-0.2, 0.2, 2)).astype(np.float32)
        hull = footprint_from_points(p)
        assert hull.dtype == np.float64
        assert {tuple(v) for v in hull} == _exact_hull(p)
        assert Polygon(hull).exterior.is_ccw


def test_objects_footprints_per_group_equal_single_calls():
    """objects_from_labels filters hull candidates of all objects in one pass."""
    rng = np.random.default_rng(6)
    pts = np.vstack([rng.normal(c, 0.01, (n, 3)) for c, n in
                     (((0, 0, 0.02), 3000), ((0.1, 0, 0.03), 40), ((0, 0.1, 0.01), 700))])
    pts = pts.astype(np.float32)
    pts[-5:] = pts[-1]  # a group whose last points coincide
    labels = np.repeat([2, 0, 1], [3000, 40, 700])
    labels[3000:3040:7] = -1
    objects = objects_from_labels(pts, labels)
    flat = objects_from_labels(np.full((3, 3), 0.05, dtype=np.float32), [0, 0, 0])
    assert_allclose(flat[0].footprint, thin_footprint([[0.05, 0.05]]))
    for o in objects:
        alone = footprint_from_points(pts[labels == o.id])
        assert {tuple(v) for v in o.footprint} == {tuple(v) for v in alone}
        assert len(o.footprint) >= 3


def test_float32_footprint_across_the_axes_is_the_exact_hull():
    """Points within 0.5 mm of the x or y axis are off OpenCV's integer grid: well
    inside the grid points' hull they are skipped, elsewhere qhull decides; both
    give the exact hull."""
    rng = np.random.default_rng(7)
    for k in range(30):
        g = np.stack(np.meshgrid(np.arange(-40, 41), np.arange(-30, 31)), -1).reshape(-1, 2)
        p = (g * 1e-3 + rng.normal(0, 2e-4, g.shape))[rng.random(len(g)) > 0.05]
        if k % 3 == 0:  # an axis on the hull: off-grid points are vertices
            p = p[p[:, 0] <= 0]
        elif k % 3 == 1:  # a bare sliver on the axis, outside the rest
            p = np.vstack([p, [[0.0, 0.05], [1e-6, -0.05]]])
        p = (p + rng.normal(0, 1e-4, 2)).astype(np.float32)
        hull = footprint_from_points(p)
        assert {tuple(v) for v in hull} == _exact_hull(p)
        assert Polygon(hull).exterior.is_ccw
