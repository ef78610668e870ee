"""The four push metrics of Danielczuk et al. (CASE 2018), Section IV.

1. Mean object separation gain. With object centroids c_1..c_n and d_wall(c) the
   distance from c to the nearest bin wall,

       D = (sum_{i<j} ||c_i - c_j|| + sum_i d_wall(c_i)) / (C(n, 2) + n),

   and the gain of a push from state 0 to state 1 is (D1 - D0) / max(D0, D1).
2.-4. Parallel-jaw, suction and overall grasp quality gains: Q*_1 - Q*_0 for
   Q_j*, Q_s* and Q_o* = max(Q_j*, Q_s*) (qualities are probabilities, so the gain is
   their difference in probability).

Degenerate cases (defined, never NaN): n = 0 gives D = 0; n = 1 gives D = d_wall(c_1)
(C(1, 2) = 0); D0 = D1 = 0 gives a separation gain of 0; a centroid outside the bin
interior has d_wall = 0.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.validation import check_bin_size, check_positive
from scipy.spatial.distance import pdist


def _check_centroids(centroids: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(centroids, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 3))
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f'expected centroids of shape (n, 2) or (n, 3), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError('expected finite centroids, got NaN/inf')
    return arr


def wall_distances(centroids: ArrayLike, bin_size: ArrayLike = DEFAULT_BIN_SIZE
                   ) -> NDArray[np.float64]:
    """Distance of each centroid to the nearest bin wall, metres.

    The walls are the planes x = +-L/2 and y = +-W/2 of the bin frame (origin at the
    floor centre, docs/CONVENTIONS.md); z plays no part. Outside the interior: 0.

    Parameters
    ----------
    centroids : (n, 2) or (n, 3) float64, metres, bin frame
    bin_size : (3,) float64, [L, W, H] metres
    """
    c = _check_centroids(centroids)
    size = check_bin_size(bin_size)
    gaps = np.column_stack([0.5 * size[0] - np.abs(c[:, 0]), 0.5 * size[1] - np.abs(c[:, 1])])
    return np.maximum(gaps.min(axis=1), 0.0) if len(c) else np.zeros(0)


def mean_object_separation(centroids: ArrayLike, bin_size: ArrayLike = DEFAULT_BIN_SIZE
                           ) -> float:
    """D of Section IV: pairwise centroid distances plus wall distances over C(n,2)+n.

    Pairwise distances are Euclidean in as many coordinates as given (pass (n, 2) for
    the planar version). Returns 0.0 for an empty scene.
    """
    c = _check_centroids(centroids)
    n = len(c)
    if n == 0:
        return 0.0
    pair_sum = float(pdist(c).sum()) if n > 1 else 0.0
    return (pair_sum + float(wall_distances(c, bin_size).sum())) / (n * (n - 1) / 2 + n)


def separation_gain(d0: float, d1: float) -> float:
    """(D1 - D0) / max(D0, D1), in [-1, 1]; 0.0 when D0 = D1 = 0."""
    d0 = check_positive(d0, 'D0', allow_zero=True)
    d1 = check_positive(d1, 'D1', allow_zero=True)
    denom = max(d0, d1)
    return 0.0 if denom == 0.0 else (d1 - d0) / denom


def quality_gain(q0: float, q1: float) -> float:
    """Q*_1 - Q*_0 for qualities in [0, 1]."""
    for name, q in (('Q0', q0), ('Q1', q1)):
        if not (np.isfinite(q) and 0.0 <= q <= 1.0):
            raise ValueError(f'expected {name} in [0, 1], got {q!r}')
    return float(q1) - float(q0)


@dataclass(frozen=True)
class PushMetrics:
    """The four metrics of one push (Section IV)."""

    separation_gain: float
    parallel_jaw_gain: float
    suction_gain: float
    overall_gain: float


def push_metrics(centroids_before: ArrayLike, centroids_after: ArrayLike,
                 quality_before, quality_after,
                 bin_size: ArrayLike = DEFAULT_BIN_SIZE) -> PushMetrics:
    """All four metrics from the centroids and the two ``QualityResult`` objects."""
    d0 = mean_object_separation(centroids_before, bin_size)
    d1 = mean_object_separation(centroids_after, bin_size)
    return PushMetrics(separation_gain(d0, d1),
                       quality_gain(quality_before.q_jaw, quality_after.q_jaw),
                       quality_gain(quality_before.q_suction, quality_after.q_suction),
                       quality_gain(quality_before.q_overall, quality_after.q_overall))
