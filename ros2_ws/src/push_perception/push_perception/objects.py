"""Per-object properties: centroid, footprint, height, points (no rclpy)."""

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.scene_check import MIN_FOOTPRINT_AREA, polygon_area
from push_core.validation import check_points
from scipy.spatial import ConvexHull, QhullError

#: Half-width (m) of the footprint given to a cluster whose points project on a
#: segment or a point (a thin edge seen end-on, points along one scan line): about
#: the PhoXi's point spacing in the bin, so the object stays in the scene as the
#: thin obstacle it is instead of a footprint every node's scene check refuses.
THIN_FOOTPRINT_HALF_WIDTH = 0.001


@dataclass(frozen=True)
class SegmentedObject:
    """One segmented object, bin frame.

    Attributes
    ----------
    id : int
        Cluster index (0 = the largest cluster of the frame).
    centroid : (3,) float64, metres
        Mean of ``points``.
    footprint : (k >= 3, 2) float64, metres
        Convex hull of ``points`` projected on the floor (z = 0), counter-clockwise;
        for a degenerate projection (a point, a segment or a hull of area below
        ``push_core.scene_check.MIN_FOOTPRINT_AREA``) the rectangle of
        :data:`THIN_FOOTPRINT_HALF_WIDTH` around it (:func:`thin_footprint`).
    height : float, metres
        Highest z of ``points``.
    points : (n, 3) float32, metres
    """

    id: int
    centroid: NDArray[np.float64]
    footprint: NDArray[np.float64]
    height: float
    points: NDArray[np.float32]


def footprint_from_points(points: ArrayLike) -> NDArray[np.float64]:
    """Convex hull of points projected on z = 0, counter-clockwise.

    Parameters
    ----------
    points : (n, 2) or (n, 3) float, metres (z ignored)

    Returns
    -------
    hull : (k, 2) float64
        k >= 3 for a proper polygon; the two extreme points for collinear input;
        the single point for coincident input; (0, 2) for no points.
    """
    pts = np.asarray(points)
    if pts.dtype.kind != 'f':
        pts = pts.astype(np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f'expected (n, 2) or (n, 3) points, got shape {pts.shape}')
    if pts.shape[0] == 0:
        return np.zeros((0, 2))
    return _footprints(pts[:, 0], pts[:, 1], np.zeros(1, dtype=np.intp))[0]


def thin_footprint(footprint: ArrayLike,
                   half_width: float = THIN_FOOTPRINT_HALF_WIDTH) -> NDArray[np.float64]:
    """A footprint every scene check accepts: ``footprint`` itself when it is a
    polygon of area >= ``MIN_FOOTPRINT_AREA``, else the rectangle of ``half_width``
    around the segment between its extreme vertices (a square around a point),
    counter-clockwise.

    Parameters
    ----------
    footprint : (k >= 1, 2) float, metres (what :func:`footprint_from_points` gives)
    half_width : float > 0, metres
    """
    ring = np.asarray(footprint, dtype=np.float64)
    if ring.ndim != 2 or ring.shape[1] != 2 or ring.shape[0] == 0:
        raise ValueError(f'expected (k >= 1, 2) footprint, got shape {ring.shape}')
    if not np.all(np.isfinite(ring)):
        raise ValueError('expected a finite footprint, got NaN/inf vertices')
    if ring.shape[0] >= 3 and polygon_area(ring) >= MIN_FOOTPRINT_AREA:
        return ring
    ends = _segment(ring)
    a, b = ends[0], ends[-1]
    length = float(np.hypot(*(b - a)))
    along = (b - a) / length if length > 0.0 else np.array([1.0, 0.0])
    across = np.array([-along[1], along[0]])
    u, v = half_width * along, half_width * across
    return np.array([a - u - v, b + u - v, b + u + v, a - u + v])


def _footprints(x: NDArray, y: NDArray, starts: NDArray[np.intp]) -> list[NDArray[np.float64]]:
    """:func:`footprint_from_points` of each group of consecutive points (x, y columns)
    starting at ``starts`` (each group non-empty).

    Exact hulls, fast: OpenCV's hull costs 15 us where qhull costs 220 us (1400
    candidates: most of a frame's footprints at 10 to 30 objects), but on float input
    it rounds the differences of coordinates to float32 and can drop or add a nearly
    collinear vertex; on int32 input it is exact (int32 differences, int64 cross
    products). So each group's hull candidates are scaled by the largest power of
    two that keeps their extent within 2^30; the candidates whose scaled coordinates
    are integers (float32 points farther than about 0.5 mm from the bin's x and y
    axes) are the same points on an integer grid, and their hull is exact. The
    others, if any, go to qhull with those hull vertices (the hull of the union is
    the hull of the two). The per-point work runs over all groups at once.
    """
    n = x.shape[0]
    keep = _hull_candidates(x, y, starts)
    cand = np.stack([x[keep], y[keep]], axis=1).astype(np.float64)
    counts = np.add.reduceat(keep.astype(np.intp), starts)  # >= 1: hull vertices stay
    cstarts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
    cx, cy = cand[:, 0], cand[:, 1]  # 1-D reductions: axis=0 on (n, 2) is 20x slower
    extent = np.maximum(np.maximum.reduceat(cx, cstarts) - np.minimum.reduceat(cx, cstarts),
                        np.maximum.reduceat(cy, cstarts) - np.minimum.reduceat(cy, cstarts))
    usable = (extent > 0) & (extent < np.inf)
    exponent = np.frexp(np.where(usable, extent, 1.0))[1]
    scale = np.repeat(np.where(usable, np.ldexp(1.0, 30 - exponent), 0.0), counts)
    scaled = cand * scale[:, None]  # exact: powers of two
    on_grid = (scaled[:, 0] == np.floor(scaled[:, 0])) & (scaled[:, 1] == np.floor(scaled[:, 1]))
    for k in range(2):  # two columns: the grid's origin per group, on-grid points only
        lo = np.minimum.reduceat(np.where(on_grid, scaled[:, k], np.inf), cstarts)
        scaled[:, k] -= np.repeat(np.where(np.isfinite(lo), lo, 0.0), counts)
    with np.errstate(invalid='ignore'):  # off-grid rows (NaN input too) are not used
        ints = np.where(on_grid[:, None], scaled, 0).astype(np.int32)  # < 2^30
    ends = np.append(starts[1:], n)
    out = []
    for g, (s, c) in enumerate(zip(cstarts, counts)):  # one hull per object
        index = (_group_hull(cand[s:s + c], on_grid[s:s + c], ints[s:s + c])
                 if c >= 3 else None)
        if index is not None and index.shape[0] >= 3:
            out.append(cand[s:s + c][index])
        else:
            out.append(_segment(np.stack([x[starts[g]:ends[g]], y[starts[g]:ends[g]]], 1)))
    return out


def _group_hull(cand: NDArray[np.float64], on_grid: NDArray[np.bool_],
                ints: NDArray[np.int32]) -> NDArray[np.intp] | None:
    """Hull vertex indices (counter-clockwise) of (c >= 3, 2) candidates, of which the
    ``on_grid`` ones have the exact integer coordinates ``ints``; None when qhull finds
    them collinear or numerically flat."""
    if on_grid.all():
        return cv2.convexHull(ints, clockwise=False, returnPoints=False).reshape(-1)
    grid = np.flatnonzero(on_grid)
    if grid.shape[0] >= 3:
        hull = grid[cv2.convexHull(ints[grid], clockwise=False,
                                   returnPoints=False).reshape(-1)]
        off = np.flatnonzero(~on_grid)
        if hull.shape[0] >= 3 and _strictly_inside(cand[hull], cand[off]):
            return hull  # the off-grid points cannot change the exact hull
        rest = np.concatenate([hull, off])
        try:
            return rest[ConvexHull(cand[rest]).vertices]  # 2D: counter-clockwise
        except QhullError:
            pass
    try:
        return ConvexHull(cand).vertices
    except QhullError:
        return None


def _strictly_inside(hull: NDArray[np.float64], pts: NDArray[np.float64],
                     margin: float = 1e-12) -> bool:
    """Whether every point lies inside the counter-clockwise polygon ``hull`` by
    more than ``margin`` (m^2, cross products; a certain answer, as the float64
    error of the products of float32-valued differences is far below it).

    Where the candidates off the integer grid (a few, on objects across the bin's
    x or y axis) are all well inside the grid points' exact hull, that is the hull:
    qhull (0.2 ms a call) is needed only for the others.
    """
    a, b = hull, np.roll(hull, -1, axis=0)  # edges: (k,) x (q,) crosses, k ~ 100
    cross = ((b[:, 0] - a[:, 0]) * (pts[:, None, 1] - a[:, 1])
             - (b[:, 1] - a[:, 1]) * (pts[:, None, 0] - a[:, 0]))
    return bool((cross > margin).all())


def _segment(xy: NDArray) -> NDArray[np.float64]:
    """Footprint of collinear or coincident points: the two extremes, or the point."""
    xy = xy.astype(np.float64)
    centred = xy - xy.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    s = centred @ vt[0]
    ends = xy[[int(np.argmin(s)), int(np.argmax(s))]]
    if np.allclose(ends[0], ends[1]):
        return ends[:1]
    return ends


def _hull_candidates(x: NDArray, y: NDArray, starts: NDArray[np.intp],
                     cells: int = 32) -> NDArray[np.bool_]:
    """Mask of the points that can be hull vertices, exactly and in O(n), per group.

    The points are in groups (objects) of consecutive rows starting at ``starts``;
    on a ``cells x cells`` grid over each group, a point whose cell has all four
    diagonal neighbour cells occupied is dominated, in every direction, by a point
    of the diagonal neighbour in that direction's quadrant, so it is not a hull
    vertex. The hull then sees the boundary cells' points only. All groups in one
    pass: per-object calls cost more in numpy overhead than in arithmetic.
    """
    n, k = x.shape[0], starts.shape[0]
    counts = np.diff(np.append(starts, n))
    x0, y0 = np.minimum.reduceat(x, starts), np.minimum.reduceat(y, starts)
    span = np.maximum(np.maximum.reduceat(x, starts) - x0,
                      np.maximum.reduceat(y, starts) - y0).astype(np.float64)
    flat = ~(span > 0)
    with np.errstate(divide='ignore'):
        scale = np.repeat(np.where(flat, 0.0, cells / span).astype(x.dtype), counts)
    # Flat cell index in a (k, side, side) grid with a cell of padding around each
    # group's grid: one index array instead of three (repeat, not a gather, per group).
    side = cells + 3
    cx = ((x - np.repeat(x0, counts)) * scale).astype(np.int32)
    cy = ((y - np.repeat(y0, counts)) * scale).astype(np.int32)
    cell = np.repeat(np.arange(k, dtype=np.int32) * side * side + side + 1, counts)
    cell += cx * side
    cell += cy
    occ = np.zeros((k, side, side), dtype=bool)
    occ.reshape(-1)[cell] = True
    dominated = np.zeros_like(occ)
    dominated[:, 1:-1, 1:-1] = (occ[:, :-2, :-2] & occ[:, 2:, 2:] & occ[:, :-2, 2:]
                                & occ[:, 2:, :-2])
    dominated[flat] = False
    return ~dominated.reshape(-1)[cell]


def objects_from_labels(points: ArrayLike, labels: ArrayLike) -> list[SegmentedObject]:
    """Group labelled points into objects.

    Parameters
    ----------
    points : (n, 3) float, metres, bin frame
    labels : (n,) int
        Cluster index per point, -1 for points of no object.

    Returns
    -------
    objects : list of SegmentedObject, ordered by label
    """
    pts = check_points(points, keep_float32=True, finite=False)
    lab = np.asarray(labels, dtype=np.intp)
    if lab.shape != (pts.shape[0],):
        raise ValueError(f'expected labels of shape ({pts.shape[0]},), got {lab.shape}')
    keep = lab >= 0
    if not keep.all():
        # compress/take: row gathers of an (n, 3) array through [] are 5x slower.
        pts, lab = np.compress(keep, pts, axis=0), lab[keep]
    if lab.shape[0] == 0:
        return []
    counts = np.bincount(lab)
    ids = np.flatnonzero(counts)
    # A stable sort of small integers is a radix sort in numpy: O(n).
    small = lab.astype(np.int16) if counts.shape[0] < 2**15 else lab
    order = np.argsort(small, kind='stable')
    pts = np.take(pts, order, axis=0)
    starts = np.concatenate([[0], np.cumsum(counts[ids])[:-1]])
    cent = np.stack([np.add.reduceat(pts[:, k], starts, dtype=np.float64)
                     for k in range(3)], axis=1) / counts[ids, None]
    tops = np.maximum.reduceat(pts[:, 2], starts)
    footprints = [thin_footprint(f) for f in _footprints(pts[:, 0], pts[:, 1], starts)]
    ends = np.append(starts[1:], pts.shape[0])
    return [SegmentedObject(id=int(i), centroid=cent[k], footprint=footprints[k],
                            height=float(tops[k]),
                            points=pts[s:e].astype(np.float32, copy=False))
            for k, (i, s, e) in enumerate(zip(ids, starts, ends))]
