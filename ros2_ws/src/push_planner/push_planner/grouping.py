"""Which objects belong together: the closest pair and small position clusters (Section V)."""

import numpy as np
from push_planner.scene import FloatArray
import shapely


def footprint_distances(footprints: list, exact_below: float = np.inf) -> FloatArray:
    """(n, n) float64 distances (metres) between footprints; 0 where they touch or overlap.

    ``exact_below``: pairs whose bounding boxes lie at least this far apart get their
    boxes' distance instead (a lower bound, itself at least ``exact_below``): for
    callers to whom any distance from there on is the same (a capped gap).
    """
    polygons = np.array([shapely.Polygon(f) for f in footprints], dtype=object)
    rows, cols = np.triu_indices(len(polygons), k=1)
    distances = np.zeros((len(polygons), len(polygons)))
    if len(rows):
        values = box_gaps(footprints, rows, cols)
        exact = values < exact_below
        values[exact] = shapely.distance(polygons[rows[exact]], polygons[cols[exact]])
        distances[rows, cols] = values
        distances[cols, rows] = values
    return distances


def boxes(footprints: list) -> tuple:
    """(n, 2) lower and upper corners of each footprint's bounding box."""
    lo = np.array([f.min(axis=0) for f in footprints]).reshape(len(footprints), 2)
    hi = np.array([f.max(axis=0) for f in footprints]).reshape(len(footprints), 2)
    return lo, hi


def box_gap(lo_a: FloatArray, hi_a: FloatArray, lo_b: FloatArray, hi_b: FloatArray
            ) -> FloatArray:
    """Distance between boxes (..., 2) corners, 0 where they overlap: a lower bound of
    the distance between the polygons they hold."""
    gap = np.maximum(np.maximum(lo_b - hi_a, lo_a - hi_b), 0.0)
    return np.hypot(gap[..., 0], gap[..., 1])


def box_gaps(footprints: list, rows, cols) -> FloatArray:
    """(p,) :func:`box_gap` of footprints rows[p] and cols[p]."""
    lo, hi = boxes(footprints)
    return box_gap(lo[rows], hi[rows], lo[cols], hi[cols])


def closest_pair(footprints: list, centroids: FloatArray) -> tuple:
    """Rows of the two closest objects (Section V: boundary shear and free space).

    Closeness is the distance between footprints, since touching objects are what
    blocks grasps; ties (e.g. several touching pairs) go to the pair whose centroids
    are closer, then to the lower rows. Distances are computed in the order of their
    bounding boxes' distance, a lower bound, until that bound (to 0.1 mm) passes the
    smallest found: the pair every distance would give.

    Parameters
    ----------
    footprints : list of (k_i, 2) float64, n >= 2
    centroids : (n, 2) float64

    Returns
    -------
    (i, j) : ints with i < j
    """
    rows, cols = np.triu_indices(len(footprints), k=1)
    bounds = box_gaps(footprints, rows, cols)
    polygons = np.array([shapely.Polygon(f) for f in footprints], dtype=object)
    gaps = np.full(len(rows), np.inf)
    order = np.argsort(bounds, kind='stable')
    best, begin, size = np.inf, 0, 8
    while begin < len(order):
        pick = order[begin:begin + size]
        if np.round(bounds[pick[0]], 4) > np.round(best, 4):
            break
        gaps[pick] = shapely.distance(polygons[rows[pick]], polygons[cols[pick]])
        best = min(best, float(gaps[pick].min()))
        begin, size = begin + size, 2 * size
    spans = np.linalg.norm(centroids[rows] - centroids[cols], axis=1)
    # Distances equal to 0.1 mm are the same for choosing; lexsort keeps it stable.
    # A pair not computed has a distance that rounds above the best: never first.
    best = np.lexsort((spans, np.round(gaps, 4)))[0]
    return int(rows[best]), int(cols[best])


def cluster_objects(centroids: FloatArray, max_distance: float, max_size: int = 3) -> list:
    """Group objects by position into clusters of one to ``max_size`` (Section V).

    Complete-linkage agglomeration: repeatedly merge the two clusters whose farthest
    centroids are closest, while that distance is at most ``max_distance`` metres and
    the merged cluster has at most ``max_size`` objects. Deterministic.

    Parameters
    ----------
    centroids : (n, 2) float64, metres
    max_distance : float, metres
    max_size : int

    Returns
    -------
    clusters : list of sorted lists of rows, ordered by their first row
    """
    link = np.linalg.norm(centroids[:, None, :] - centroids[None, :, :], axis=2)
    np.fill_diagonal(link, np.inf)
    clusters = [[i] for i in range(len(centroids))]
    alive = np.ones(len(centroids), dtype=bool)
    sizes = np.ones(len(centroids), dtype=np.int64)
    while True:
        allowed = (alive[:, None] & alive[None, :]
                   & (sizes[:, None] + sizes[None, :] <= max_size))
        candidates = np.where(allowed, link, np.inf)
        a, b = np.unravel_index(int(np.argmin(candidates)), candidates.shape)
        if not candidates[a, b] <= max_distance:
            break
        a, b = min(a, b), max(a, b)
        # Complete linkage: the merged cluster is as far from c as its farther part.
        link[a, :] = np.maximum(link[a, :], link[b, :])
        link[:, a] = link[a, :]
        link[a, a] = np.inf
        clusters[a] += clusters[b]
        sizes[a] += sizes[b]
        alive[b] = False
    return sorted((sorted(clusters[i]) for i in np.flatnonzero(alive)), key=lambda c: c[0])
