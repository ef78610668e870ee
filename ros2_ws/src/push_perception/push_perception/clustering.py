"""Euclidean cluster extraction with PCL's semantics (no rclpy).

Two points are neighbours when their distance is at most ``tolerance``; clusters
are the connected components of that radius graph (what PCL's
``EuclideanClusterExtraction`` and Open3D's ``cluster_dbscan(min_points=1)``
compute). As in PCL, clusters with fewer than ``min_size`` or more than
``max_size`` points are dropped (not split, not merged), and the kept clusters
are ordered by decreasing size.

:func:`grid_components` computes the same components faster for points that come
with their voxel cells (voxel centroids): most edges are certain from the cells
alone, and only the points near another component need distances.
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.validation import check_points
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def radius_graph_components(points: ArrayLike, tolerance: float) -> NDArray[np.intp]:
    """Connected components of the graph joining points at distance <= tolerance.

    Parameters
    ----------
    points : (n, 3) float, metres
    tolerance : float, metres, > 0

    Returns
    -------
    labels : (n,) intp
        Component index per point, in ``[0, number of components)``.
    """
    pts = check_points(points, keep_float32=True, finite=False).astype(np.float64)
    if not tolerance > 0:
        raise ValueError(f'expected cluster_tolerance > 0, got {tolerance}')
    n = pts.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    pairs = cKDTree(pts).query_pairs(tolerance, output_type='ndarray')
    graph = coo_matrix((np.ones(pairs.shape[0], dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                       shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.intp)


def grid_components(points: ArrayLike, cells: ArrayLike, voxel_size: float,
                    tolerance: float, max_grid_cells: int = 20_000_000,
                    min_occupancy: float = 0.005) -> NDArray[np.intp]:
    """:func:`radius_graph_components` of points that each lie in a cell of a grid.

    The partition is exactly that of :func:`radius_graph_components` (labels may be
    numbered differently); any ``cells`` give it, good cells give it fast. With
    ``w`` the measured extent of the points within their cells per axis (about
    ``voxel_size`` for voxel centroids), two points whose cells differ by ``d``
    are at most ``|(|d| * voxel_size + w)|`` apart and at least
    ``|max(|d| * voxel_size - w, 0)|``. So:

    1. cells at offsets in {-1, 0, 1}^3 whose largest distance is within the
       tolerance are certainly joined: ``scipy.ndimage.label`` of the occupancy
       grid with that neighbourhood gives components that each lie inside one
       radius-graph component;
    2. an edge between two such components joins points that both have a point of
       another component within the box of offsets whose smallest distance is
       within the tolerance (a max and a min filter of the label grid's columns
       find a superset of them);
       only these frontier points get exact distances (cKDTree, as
       :func:`radius_graph_components`), and the components they join are merged.

    When no offset is certain (tolerance below about ``sqrt(6) * voxel_size``), the
    grid has more than ``max_grid_cells`` cells, or fewer than ``min_occupancy`` of
    its cells are occupied (then the grid's fixed cost exceeds the cKDTree's: on
    this machine at the default 10 mm / 3 mm, about 35 ns per grid cell against 1.5
    to 7 us per point, the most on piles, whose dense neighbourhoods give many
    pairs: at 2 % occupancy the grid takes 4 to 11 ms where the cKDTree takes 12 to
    32 ms), it is :func:`radius_graph_components`.

    Parameters
    ----------
    points : (n, 3) float, metres
    cells : (n, 3) int
        Integer cell of each point on a grid of spacing ``voxel_size`` (e.g. the
        ``cells`` of :func:`push_perception.filters.voxel_downsample`).
    voxel_size : float, metres, > 0
    tolerance : float, metres, > 0
    max_grid_cells : int
    min_occupancy : float
        Occupied fraction of the grid's cells below which the cKDTree is used.

    Returns
    -------
    labels : (n,) intp
        Component index per point, in ``[0, number of components)``.
    """
    pts = check_points(points, keep_float32=True, finite=False).astype(np.float64)
    cel = np.asarray(cells)
    if cel.shape != pts.shape or cel.dtype.kind not in 'iu':
        raise ValueError(f'expected integer cells of shape {pts.shape}, got '
                         f'{cel.dtype} {cel.shape}')
    if not voxel_size > 0 or not tolerance > 0:
        raise ValueError(f'expected voxel_size > 0 and cluster_tolerance > 0, got '
                         f'{voxel_size} and {tolerance}')
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    # Column by column: axis=0 reductions over a short last axis are several times slower.
    cel = np.stack([c - c.min() for c in cel.astype(np.intp).T], axis=1)
    dims = np.array([int(c.max()) + 1 for c in cel.T])
    # The same for all points but for where in the cell:
    offset = [p - c * voxel_size for p, c in zip(pts.T, cel.T)]
    extent = np.array([o.max() - o.min() for o in offset])
    sure = _sure_neighbours(voxel_size, tolerance, extent)
    n_cells = int(np.prod(dims))
    if sure is None or n_cells > max_grid_cells or pts.shape[0] < min_occupancy * n_cells:
        return radius_graph_components(pts, tolerance)
    # Grid laid out (z, x, y): the column reductions below run over the first axis
    # (whole planes at a time), where over a short last axis they cost 15 times more.
    occupied = np.zeros(dims[[2, 0, 1]], dtype=bool)
    at = (cel[:, 2], cel[:, 0], cel[:, 1])
    occupied[at] = True
    grid, count = ndimage.label(occupied, structure=sure.transpose(2, 0, 1))
    own = grid[at].astype(np.intp) - 1
    if count == 1:
        return own
    # Box of offsets that may hold a neighbour: |d| * voxel_size - w <= tolerance.
    # Its columns (any height) hold a superset of those neighbours: 2-D filters of
    # each column's largest and smallest label find the points with another
    # component in them, at a tenth of the cost of 3-D filters on the grid; the
    # extra frontier points cost only cKDTree distances, and the pairs are exact.
    reach = np.floor((tolerance * (1 + 1e-9) + extent) / voxel_size).astype(int)
    size = tuple(2 * reach[:2] + 1)
    big = np.iinfo(grid.dtype).max
    column = (cel[:, 0], cel[:, 1])
    top = ndimage.maximum_filter(grid.max(axis=0), size=size, mode='constant',
                                 cval=0)[column]
    low = ndimage.minimum_filter(np.where(occupied, grid, big).min(axis=0), size=size,
                                 mode='constant', cval=big)[column]
    frontier = np.flatnonzero((top != own + 1) | (low != own + 1))
    pairs = cKDTree(pts[frontier]).query_pairs(tolerance, output_type='ndarray')
    a, b = own[frontier[pairs[:, 0]]], own[frontier[pairs[:, 1]]]
    cross = a != b
    merged = coo_matrix((np.ones(int(cross.sum()), dtype=np.int8), (a[cross], b[cross])),
                        shape=(count, count))
    _, component = connected_components(merged, directed=False)
    return component[own].astype(np.intp)


def _sure_neighbours(voxel_size: float, tolerance: float,
                     extent: NDArray) -> NDArray[np.bool_] | None:
    """(3, 3, 3) mask of the cell offsets whose points are certainly within tolerance."""
    d = np.abs(np.indices((3, 3, 3)) - 1).reshape(3, -1).T  # the 27 offsets
    farthest = np.sqrt((((d * voxel_size) + extent) ** 2).sum(axis=1))
    sure = (farthest <= tolerance * (1 - 1e-9)).reshape(3, 3, 3)
    return sure if sure.sum() > 1 else None


def euclidean_clusters(points: ArrayLike, tolerance: float, min_size: int = 1,
                       max_size: int | None = None, cells: ArrayLike | None = None,
                       voxel_size: float | None = None) -> NDArray[np.intp]:
    """Euclidean cluster labels, PCL semantics.

    Parameters
    ----------
    points : (n, 3) float, metres
    tolerance : float, metres
        PCL's ``cluster_tolerance``.
    min_size, max_size : int
        PCL's ``min_cluster_size`` and ``max_cluster_size`` (inclusive); None
        means no upper bound.
    cells : (n, 3) int or None
        Voxel cell of each point and ``voxel_size`` its grid spacing: the same
        partition, computed with :func:`grid_components`.
    voxel_size : float or None, metres

    Returns
    -------
    labels : (n,) intp
        Cluster index in ``[0, k)`` with cluster 0 the largest (ties broken by
        the smallest point index), or -1 for points of dropped clusters.

    Raises
    ------
    ValueError
        Non-positive tolerance, ``min_size < 1`` or ``max_size < min_size``.
    """
    if min_size < 1:
        raise ValueError(f'expected min_cluster_size >= 1, got {min_size}')
    if max_size is not None and max_size < min_size:
        raise ValueError(f'expected max_cluster_size >= min_cluster_size {min_size}, '
                         f'got {max_size}')
    if cells is None:
        comp = radius_graph_components(points, tolerance)
    else:
        comp = grid_components(points, cells, voxel_size, tolerance)
    return relabel_by_size(comp, min_size, max_size)


def relabel_by_size(labels: ArrayLike, min_size: int = 1,
                    max_size: int | None = None) -> NDArray[np.intp]:
    """Drop components outside ``[min_size, max_size]``; order the rest by size.

    Parameters
    ----------
    labels : (n,) int, >= 0

    Returns
    -------
    labels : (n,) intp, largest cluster 0, dropped points -1
    """
    comp = np.asarray(labels, dtype=np.intp)
    if comp.shape[0] == 0:
        return comp.copy()
    sizes = np.bincount(comp)
    first = np.full(sizes.shape[0], comp.shape[0], dtype=np.intp)
    np.minimum.at(first, comp, np.arange(comp.shape[0]))
    keep = (sizes >= min_size) & (sizes <= (max_size if max_size is not None else sizes.max()))
    order = np.lexsort((first, -sizes))
    order = order[keep[order]]
    new = np.full(sizes.shape[0], -1, dtype=np.intp)
    new[order] = np.arange(order.shape[0])
    return new[comp]
