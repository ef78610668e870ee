"""Per-object properties: centroid, footprint, height, points (no rclpy)."""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.validation import check_points
from scipy.spatial import ConvexHull, QhullError


@dataclass(frozen=True)
class SegmentedObject:
    """One segmented object, bin frame.

    Attributes
    ----------
    id : int
        Cluster index (0 = the largest cluster of the frame).
    centroid : (3,) float64, metres
        Mean of ``points``.
    footprint : (k, 2) float64, metres
        Convex hull of ``points`` projected on the floor (z = 0), counter-clockwise;
        k = 1 or 2 for a degenerate (point or collinear) projection.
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
    # Filter in the points' own dtype; only the candidates become float64.
    cand = (np.unique(pts[:, :2], axis=0) if pts.shape[0] < 64
            else _hull_candidates(pts[:, :2])).astype(np.float64)
    if cand.shape[0] >= 3:
        try:
            hull = ConvexHull(cand)
            return cand[hull.vertices]  # 2D qhull vertices are counter-clockwise
        except QhullError:
            pass  # collinear or numerically flat: fall through to the segment
    xy = pts[:, :2].astype(np.float64)
    centred = xy - xy.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    s = centred @ vt[0]
    ends = xy[[int(np.argmin(s)), int(np.argmax(s))]]
    if np.allclose(ends[0], ends[1]):
        return ends[:1]
    return ends


def _hull_candidates(xy: NDArray, cells: int = 32) -> NDArray:
    """Drop points that cannot be hull vertices, exactly and in O(n).

    On a ``cells x cells`` grid over the points, a point whose cell has all four
    diagonal neighbour cells occupied is dominated, in every direction, by a point
    of the diagonal neighbour in that direction's quadrant, so it is not a hull
    vertex. qhull then sees the boundary cells' points only.
    """
    x, y = xy[:, 0], xy[:, 1]
    x0, y0 = x.min(), y.min()  # 1-D reductions: much faster than axis=0 on (n, 2)
    span = float(max(x.max() - x0, y.max() - y0))
    if not span > 0:
        return xy
    scale = xy.dtype.type(cells / span)
    cx = ((x - x0) * scale).astype(np.intp)
    cy = ((y - y0) * scale).astype(np.intp)
    occ = np.zeros((cells + 3, cells + 3), dtype=bool)  # empty cells of padding around
    occ[cx + 1, cy + 1] = True
    dominated = occ[:-2, :-2] & occ[2:, 2:] & occ[:-2, 2:] & occ[2:, :-2]
    return xy[~dominated[cx, cy]]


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
        pts, lab = pts[keep], lab[keep]
    if lab.shape[0] == 0:
        return []
    counts = np.bincount(lab)
    ids = np.flatnonzero(counts)
    # A stable sort of small integers is a radix sort in numpy: O(n).
    small = lab.astype(np.int16) if counts.shape[0] < 2**15 else lab
    order = np.argsort(small, kind='stable')
    pts = pts[order]
    starts = np.concatenate([[0], np.cumsum(counts[ids])[:-1]])
    cent = np.stack([np.add.reduceat(pts[:, k], starts, dtype=np.float64)
                     for k in range(3)], axis=1) / counts[ids, None]
    tops = np.maximum.reduceat(pts[:, 2], starts)
    groups = np.split(pts, starts[1:])
    return [SegmentedObject(id=int(i), centroid=cent[k],
                            footprint=footprint_from_points(groups[k]),
                            height=float(tops[k]),
                            points=groups[k].astype(np.float32, copy=False))
            for k, i in enumerate(ids)]
