"""Tests of push_planner.grouping: closest pair and small clusters."""

import numpy as np
from push_planner.grouping import closest_pair, cluster_objects, footprint_distances
from push_planner.synthetic import box_footprint
import pytest


def test_footprint_distances_touching_and_apart():
    a = box_footprint([0.0, 0.0], [0.02, 0.02])
    b = box_footprint([0.04, 0.0], [0.02, 0.02])      # touches a
    c = box_footprint([0.0, 0.10], [0.02, 0.02])      # 0.06 above a
    d = footprint_distances([a, b, c])
    assert d[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert d[0, 2] == pytest.approx(0.06)
    assert np.allclose(d, d.T)


def test_closest_pair_prefers_touching_then_closer_centres():
    footprints = [box_footprint([-0.1, 0.0], [0.02, 0.02]),
                  box_footprint([0.0, 0.0], [0.03, 0.02]),
                  box_footprint([0.05, 0.0], [0.02, 0.02]),   # touches 1, centres 0.05
                  box_footprint([0.0, 0.04], [0.02, 0.02])]   # touches 1, centres 0.04
    centroids = np.array([f.mean(axis=0) for f in footprints])
    assert closest_pair(footprints, centroids) == (1, 3)


def test_clusters_are_at_most_three_and_far_objects_alone():
    centroids = np.array([[0.0, 0.0], [0.03, 0.0], [0.06, 0.0], [0.09, 0.0],
                          [-0.15, 0.1]])
    clusters = cluster_objects(centroids, max_distance=0.1, max_size=3)
    # Complete linkage merges the 0.03 m neighbours pairwise; a cluster of four is
    # not allowed, so the two pairs stay apart.
    assert clusters == [[0, 1], [2, 3], [4]]


def test_clusters_respect_distance():
    centroids = np.array([[0.0, 0.0], [0.05, 0.0], [0.3, 0.0]])
    assert cluster_objects(centroids, 0.06) == [[0, 1], [2]]
    assert cluster_objects(centroids, 0.04) == [[0], [1], [2]]
    assert cluster_objects(centroids, 0.5, max_size=1) == [[0], [1], [2]]


def _closest_pair_every_distance(footprints, centroids):
    """closest_pair's rule on every pair's distance (the direct way)."""
    rows, cols = np.triu_indices(len(footprints), k=1)
    gaps = footprint_distances(footprints)[rows, cols]
    spans = np.linalg.norm(centroids[rows] - centroids[cols], axis=1)
    best = np.lexsort((spans, np.round(gaps, 4)))[0]
    return int(rows[best]), int(cols[best])


@pytest.mark.parametrize('seed', range(8))
def test_closest_pair_computes_distances_only_until_their_bound_passes_the_best(seed):
    """Distances in the order of their boxes' distance, stopped once that lower bound
    rounds above the best: the pair every distance gives, ties (touching squares on a
    grid, all at 0) broken as before."""
    from push_planner.synthetic import random_box_scene
    rng = np.random.default_rng(seed)
    scenes = [[o.footprint for o in random_box_scene(int(rng.integers(2, 30)), rng).objects]]
    cells = rng.choice(36, size=int(rng.integers(3, 14)), replace=False)
    scenes.append([box_footprint([-0.09 + (c % 6) * 0.03, -0.09 + (c // 6) * 0.03],
                                 [0.03, 0.03]) for c in cells])
    for footprints in scenes:
        centroids = np.array([f.mean(axis=0) for f in footprints])
        centroids = centroids + rng.normal(0.0, 1e-3, centroids.shape)
        assert closest_pair(footprints, centroids) == _closest_pair_every_distance(
            footprints, centroids)
    # exact_below: pairs boxed at least that far apart keep their boxes' distance.
    footprints = scenes[0]
    full = footprint_distances(footprints)
    capped = footprint_distances(footprints, 0.02)
    near = full < 0.02
    assert np.array_equal(capped[near], full[near]) and (capped[~near] >= 0.02).all()
    assert (capped <= full + 1e-12).all()
