"""push_perception.clustering against independent implementations."""

import numpy as np
from numpy.testing import assert_array_equal
from push_perception.clustering import (euclidean_clusters, grid_components,
                                        radius_graph_components, relabel_by_size)
from push_perception.filters import voxel_downsample
import pytest


def _union_find_partition(pts, tol):
    """Brute force: all pairwise distances, union-find; returns a set of frozensets."""
    n = len(pts)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    for i, j in zip(*np.nonzero(np.triu(d <= tol, 1))):
        parent[find(i)] = find(j)
    groups = {}
    for i in range(n):
        groups.setdefault(find(i), set()).add(i)
    return {frozenset(g) for g in groups.values()}


def _partition(labels):
    return {frozenset(np.flatnonzero(labels == k).tolist()) for k in np.unique(labels)
            if k >= 0}


def _random_cloud(rng, n=600):
    centres = rng.uniform(-0.15, 0.15, (8, 3))
    return centres[rng.integers(0, 8, n)] + rng.normal(0, 0.01, (n, 3))


@pytest.mark.parametrize('seed', range(6))
def test_partition_equals_union_find(seed):
    rng = np.random.default_rng(seed)
    pts = _random_cloud(rng)
    tol = float(rng.uniform(0.004, 0.02))
    labels = euclidean_clusters(pts, tol)
    assert (labels >= 0).all()
    assert _partition(labels) == _union_find_partition(pts, tol)


def test_partition_equals_open3d_dbscan_min_points_1():
    import open3d as o3d  # pinned in requirements.txt: a broken install fails here
    rng = np.random.default_rng(42)
    for _ in range(3):
        pts = _random_cloud(rng, 2000)
        tol = float(rng.uniform(0.004, 0.015))
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        o3d_labels = np.asarray(pcd.cluster_dbscan(eps=tol, min_points=1))
        assert _partition(euclidean_clusters(pts, tol)) == _partition(o3d_labels)


VOXEL = 0.003


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('ratio', [0.7, 1.0, 1.5, np.sqrt(6), 2.5, 3.0, 3.2, 2 * np.sqrt(3),
                                   3.5, 5.0])
def test_grid_components_equal_union_find_on_voxel_centroids(seed, ratio, monkeypatch):
    """At, below and above the voxel spacing, and at each bound where offsets become sure."""
    rng = np.random.default_rng(seed)
    # Thin noisy sheets and blobs: many voxels near one another, some just apart.
    pts = np.vstack([_random_cloud(rng, 500) * [1, 1, 0.3],
                     rng.uniform(-0.03, 0.03, (300, 3)) * [1, 1, 0.1]])
    origin = rng.uniform(-0.2, -0.19, 3)
    cents, _, cells = voxel_downsample(pts, VOXEL, origin, return_cells=True)
    tol = float(ratio * VOXEL)
    truth = _union_find_partition(cents, tol)
    assert len(truth) > 1
    reference = euclidean_clusters(cents, tol, 2, 300)
    assert _partition(grid_components(cents, cells, VOXEL, tol)) == truth  # sparse: cKDTree
    assert_array_equal(euclidean_clusters(cents, tol, 2, 300, cells, VOXEL), reference)
    if ratio >= 2.5:  # face neighbours are sure from 2.45 voxels: no exact fallback
        import push_perception.clustering as clustering
        monkeypatch.setattr(clustering, 'radius_graph_components', None)
    got = grid_components(cents, cells, VOXEL, tol, min_occupancy=0.0)
    assert _partition(got) == truth
    assert set(np.unique(got)) == set(range(len(truth)))  # labels 0 .. k-1
    assert_array_equal(relabel_by_size(got, 2, 300), reference)


def test_grid_components_any_cells_give_the_same_partition():
    rng = np.random.default_rng(7)
    cents, _, cells = voxel_downsample(_random_cloud(rng, 800), VOXEL, return_cells=True)
    tol = 3.4 * VOXEL
    truth = _union_find_partition(cents, tol)
    # Cells of a coarser grid (several points per cell), shuffled cells (no bound
    # holds: the exact fallback), and a grid too large for max_grid_cells.
    assert _partition(grid_components(cents, cells // 2, 2 * VOXEL, tol, 10**7, 0)) == truth
    assert _partition(grid_components(cents, rng.permutation(cells), VOXEL, tol, 10**7,
                                      0)) == truth
    assert _partition(grid_components(cents, cells, VOXEL, tol, max_grid_cells=10)) == truth
    assert_array_equal(grid_components(cents, cells, VOXEL, 0.5 * VOXEL),
                       radius_graph_components(cents, 0.5 * VOXEL))


def test_grid_components_edge_cases_and_errors():
    assert grid_components(np.zeros((0, 3)), np.zeros((0, 3), int), VOXEL, 0.01).shape == (0,)
    assert_array_equal(grid_components([[0, 0, 0]], [[5, 5, 5]], VOXEL, 0.01), [0])
    # One sheet: one label from the grid alone.
    xy = np.stack(np.meshgrid(np.arange(20), np.arange(10)), -1).reshape(-1, 2)
    cells = np.column_stack([xy, np.zeros(len(xy), int)])
    cents = (cells + 0.5) * VOXEL
    assert_array_equal(grid_components(cents, cells, VOXEL, 0.01), np.zeros(len(xy)))
    # A sparse grid (0.5 % occupied) goes to the cKDTree; any occupancy, one answer.
    sparse = np.vstack([cells, cells + [0, 0, 60]])
    cents = (sparse + 0.5) * VOXEL
    labels = grid_components(cents, sparse, VOXEL, 0.01, min_occupancy=0.0)
    assert len(np.unique(labels)) == 2
    assert_array_equal(grid_components(cents, sparse, VOXEL, 0.01), labels)
    # Two sheets with 4 empty columns between: 15 mm between facing centres.
    two = np.vstack([cells, cells + [24, 0, 0]])
    cents = (two + 0.5) * VOXEL
    assert len(np.unique(grid_components(cents, two, VOXEL, 0.01))) == 2
    assert len(np.unique(grid_components(cents, two, VOXEL, 0.0151))) == 1  # 5 x 3 mm
    with pytest.raises(ValueError, match=r'expected integer cells of shape \(2, 3\)'):
        grid_components(np.zeros((2, 3)), np.zeros((2, 3)), VOXEL, 0.01)
    with pytest.raises(ValueError, match='expected voxel_size > 0 and cluster_tolerance > 0'):
        grid_components(np.zeros((2, 3)), np.zeros((2, 3), int), 0.0, 0.01)


def test_size_limits_drop_clusters_like_pcl():
    rng = np.random.default_rng(3)
    sizes = [50, 10, 200, 3]
    pts = np.vstack([rng.normal(0, 0.002, (s, 3)) + [k * 0.1, 0, 0]
                     for k, s in enumerate(sizes)])
    labels = euclidean_clusters(pts, 0.01, min_size=10, max_size=100)
    # Kept: the 50- and 10-point clusters, largest first; 200 and 3 dropped, not split.
    assert_array_equal(np.bincount(labels[labels >= 0]), [50, 10])
    assert (labels[:50] == 0).all() and (labels[50:60] == 1).all()
    assert (labels[60:] == -1).all()
    assert_array_equal(np.bincount(euclidean_clusters(pts, 0.01)), [200, 50, 10, 3])


def test_ties_ordered_by_first_point_and_edge_cases():
    assert_array_equal(relabel_by_size([2, 2, 0, 0, 1]), [0, 0, 1, 1, 2])
    assert euclidean_clusters(np.zeros((0, 3)), 0.01).shape == (0,)
    assert_array_equal(euclidean_clusters([[0, 0, 0]], 0.01), [0])
    assert_array_equal(euclidean_clusters([[0, 0, 0]], 0.01, min_size=2), [-1])
    # Exactly at the tolerance is a neighbour (distance <= tolerance).
    assert_array_equal(euclidean_clusters([[0, 0, 0], [0.01, 0, 0]], 0.01), [0, 0])
    assert_array_equal(euclidean_clusters([[0, 0, 0], [0.0101, 0, 0]], 0.01), [0, 1])


def test_errors():
    with pytest.raises(ValueError, match='expected cluster_tolerance > 0, got 0'):
        euclidean_clusters(np.zeros((2, 3)), 0.0)
    with pytest.raises(ValueError, match='expected min_cluster_size >= 1, got 0'):
        euclidean_clusters(np.zeros((2, 3)), 0.01, min_size=0)
    with pytest.raises(ValueError, match='expected max_cluster_size >= min_cluster_size 5'):
        euclidean_clusters(np.zeros((2, 3)), 0.01, min_size=5, max_size=4)
    with pytest.raises(ValueError, match=r'expected points of shape \(n, 3\)'):
        euclidean_clusters(np.zeros((2, 2)), 0.01)
