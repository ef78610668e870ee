"""Calibration of predicted grasp quality against executed grasps.

A robust quality is a predicted probability of success; executed grasps give the
outcomes. Reliability diagram bins (equal-width over [0, 1]), expected calibration
error and Brier score, as in Guo et al., "On Calibration of Modern Neural Networks"
(ICML 2017), Sec. 2:

- bin b holds the grasps with predicted quality in [lo_b, hi_b) (the last bin
  includes 1);
- ECE = sum_b (n_b / n) |mean predicted_b - success rate_b| over non-empty bins;
- Brier score = mean (predicted - outcome)^2;
- AUC = area under the ROC curve (how well the quality ranks successes above failures,
  whatever its calibration).
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import rankdata

#: The identity calibration map (knots_x, knots_y): a score reported as it is.
IDENTITY_MAP = ((0.0, 1.0), (0.0, 1.0))


def check_predictions(predicted: ArrayLike, outcome: ArrayLike
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(n,) float64 predictions in [0, 1] and (n,) float64 outcomes in {0, 1}.

    Raises
    ------
    ValueError
        Different lengths, no grasps, NaN or a prediction outside [0, 1], an outcome
        other than 0/1 (or False/True).
    """
    p = np.asarray(predicted, dtype=np.float64).reshape(-1)
    o = np.asarray(outcome, dtype=np.float64).reshape(-1)
    if len(p) != len(o):
        raise ValueError(f'expected as many outcomes as predictions, got {len(o)} and '
                         f'{len(p)}')
    if len(p) == 0:
        raise ValueError('expected at least one grasp, got none')
    if not np.all(np.isfinite(p)) or np.any((p < 0.0) | (p > 1.0)):
        raise ValueError('expected predicted qualities in [0, 1], got '
                         f'{p[~((p >= 0.0) & (p <= 1.0))][:5].tolist()}')
    if not np.all((o == 0.0) | (o == 1.0)):
        raise ValueError(f'expected outcomes 0 or 1, got {np.unique(o)[:5].tolist()}')
    return p, o


def reliability_bins(predicted: ArrayLike, outcome: ArrayLike, n_bins: int = 10
                     ) -> list[dict]:
    """Equal-width bins over [0, 1]: ``lo``, ``hi``, ``n``, ``mean_predicted``,
    ``success_rate`` (the last two NaN for an empty bin)."""
    p, o = check_predictions(predicted, outcome)
    if isinstance(n_bins, bool) or int(n_bins) != n_bins or n_bins < 1:
        raise ValueError(f'expected n_bins >= 1, got {n_bins!r}')
    n_bins = int(n_bins)
    index = np.minimum((p * n_bins).astype(np.int64), n_bins - 1)
    bins = []
    for b in range(n_bins):
        mask = index == b
        n = int(mask.sum())
        bins.append({'lo': b / n_bins, 'hi': (b + 1) / n_bins, 'n': n,
                     'mean_predicted': float(p[mask].mean()) if n else float('nan'),
                     'success_rate': float(o[mask].mean()) if n else float('nan')})
    return bins


def expected_calibration_error(predicted: ArrayLike, outcome: ArrayLike,
                               n_bins: int = 10) -> float:
    """ECE over ``n_bins`` equal-width bins (see the module docstring)."""
    bins = reliability_bins(predicted, outcome, n_bins)
    total = sum(b['n'] for b in bins)
    return float(sum(b['n'] / total * abs(b['mean_predicted'] - b['success_rate'])
                     for b in bins if b['n']))


def brier_score(predicted: ArrayLike, outcome: ArrayLike) -> float:
    """Mean squared difference between predicted quality and outcome."""
    p, o = check_predictions(predicted, outcome)
    return float(np.mean((p - o) ** 2))


def roc_auc(predicted: ArrayLike, outcome: ArrayLike) -> float | None:
    """Area under the ROC curve: the probability that a random success is predicted
    higher than a random failure, ties counting one half (Mann-Whitney U / (n1 n0));
    None without both outcomes."""
    p, o = check_predictions(predicted, outcome)
    n1 = int(o.sum())
    n0 = len(o) - n1
    if n1 == 0 or n0 == 0:
        return None
    ranks = rankdata(p)
    return float((ranks[o == 1].sum() - n1 * (n1 + 1) / 2.0) / (n1 * n0))


def calibration_summary(predicted: ArrayLike, outcome: ArrayLike, n_bins: int = 10) -> dict:
    """``n``, ``ece``, ``brier``, ``auc``, ``success_rate``, ``mean_predicted`` and ``bins``
    (JSON-ready; empty bins have ``null`` mean and rate)."""
    p, o = check_predictions(predicted, outcome)
    bins = reliability_bins(p, o, n_bins)
    for b in bins:
        if not b['n']:
            b['mean_predicted'] = b['success_rate'] = None
    return {'n': int(len(p)), 'ece': expected_calibration_error(p, o, n_bins),
            'brier': brier_score(p, o), 'auc': roc_auc(p, o), 'success_rate': float(o.mean()),
            'mean_predicted': float(p.mean()), 'bins': bins}


def isotonic_map(predicted: ArrayLike, outcome: ArrayLike, min_block: int = 10
                 ) -> tuple[tuple, tuple]:
    """Monotone map from predicted quality to success probability (isotonic regression,
    pool adjacent violators; Zadrozny and Elkan, KDD 2002).

    Grasps are sorted by prediction (ties pooled first); adjacent blocks are merged
    while a block's success rate is not above its predecessor's or it holds fewer than
    ``min_block`` grasps. Each block becomes a knot (its mean prediction, its success
    rate), so the map, interpolated linearly between knots, is strictly increasing.

    Returns
    -------
    knots_x, knots_y : tuple of float
        Increasing mean predictions and success rates (at least one knot).
    """
    p, o = check_predictions(predicted, outcome)
    if isinstance(min_block, bool) or int(min_block) != min_block or min_block < 1:
        raise ValueError(f'expected min_block >= 1, got {min_block!r}')
    order = np.argsort(p, kind='stable')
    values, start = np.unique(p[order], return_index=True)
    counts = np.diff(np.r_[start, len(p)])
    sums = np.add.reduceat(o[order], start)
    # Blocks as [prediction sum, success sum, count]; merge backwards on violation.
    blocks = []
    for v, s, c in zip(values * counts, sums, counts):
        blocks.append([float(v), float(s), int(c)])
        while len(blocks) > 1 and (blocks[-1][1] / blocks[-1][2] <= blocks[-2][1] / blocks[-2][2]
                                   or blocks[-2][2] < min_block):
            v2, s2, c2 = blocks.pop()
            blocks[-1] = [blocks[-1][0] + v2, blocks[-1][1] + s2, blocks[-1][2] + c2]
    if len(blocks) > 1 and blocks[-1][2] < min_block:
        v2, s2, c2 = blocks.pop()
        blocks[-1] = [blocks[-1][0] + v2, blocks[-1][1] + s2, blocks[-1][2] + c2]
    # Knots are rounded to 6 decimals; blocks whose means round alike are pooled, or
    # the map would repeat a quality (check_calibration_map refuses it).
    pooled = []
    for block in blocks:
        if pooled and round(block[0] / block[2], 6) == round(pooled[-1][0] / pooled[-1][2], 6):
            pooled[-1] = [a + b for a, b in zip(pooled[-1], block)]
        else:
            pooled.append(list(block))
    return (tuple(round(b[0] / b[2], 6) for b in pooled),
            tuple(round(b[1] / b[2], 6) for b in pooled))


def check_calibration_map(knots_x: ArrayLike, knots_y: ArrayLike
                          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Knots of a monotone map as float64 arrays.

    Raises
    ------
    ValueError
        Different lengths, no knot, values outside [0, 1], x not strictly increasing or
        y decreasing.
    """
    x = np.asarray(knots_x, dtype=np.float64).reshape(-1)
    y = np.asarray(knots_y, dtype=np.float64).reshape(-1)
    if len(x) != len(y) or len(x) == 0:
        raise ValueError(f'expected as many (>= 1) probabilities as qualities, got '
                         f'{len(y)} and {len(x)}')
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and x.min() >= 0.0
            and x.max() <= 1.0 and y.min() >= 0.0 and y.max() <= 1.0):
        raise ValueError('expected calibration knots in [0, 1]')
    if np.any(np.diff(x) <= 0.0) or np.any(np.diff(y) < 0.0):
        raise ValueError('expected strictly increasing qualities and non-decreasing '
                         'probabilities')
    return x, y


def calibrated(quality: ArrayLike, knots_x: ArrayLike, knots_y: ArrayLike
               ) -> NDArray[np.float64]:
    """Quality mapped to success probability by the knots of :func:`isotonic_map`
    (linear between knots, constant beyond them); a quality of 0 (no grasp) stays 0.
    """
    x, y = check_calibration_map(knots_x, knots_y)
    q = np.asarray(quality, dtype=np.float64)
    return np.where(q > 0.0, np.interp(q, x, y), 0.0)


def _check_design(features: ArrayLike, outcome: ArrayLike
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    x = np.asarray(features, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f'expected features of shape (n, k), got {x.shape}')
    if not np.all(np.isfinite(x)):
        raise ValueError('expected finite features')
    _, o = check_predictions(np.zeros(len(x)), outcome)
    return x, o


def logistic_fit(features: ArrayLike, outcome: ArrayLike, l2: float = 0.01,
                 max_iter: int = 100) -> tuple[float, NDArray[np.float64]]:
    """Logistic regression P(success) = 1 / (1 + exp(-(b + features @ w))) by Newton's
    method (iteratively reweighted least squares).

    The features are standardised for the fit (an L2 penalty ``l2`` on the standardised
    weights, none on the intercept, keeps separable data finite) and the coefficients
    returned in the features' own units.

    Parameters
    ----------
    features : (n, k) float
    outcome : (n,) 0/1

    Returns
    -------
    intercept : float
    weights : (k,) float64, per unit of each feature

    Raises
    ------
    ValueError
        A shape other than (n, k), non-finite features, outcomes other than 0/1, a
        constant feature, a negative ``l2``.
    """
    x, o = _check_design(features, outcome)
    if not l2 >= 0.0:
        raise ValueError(f'expected l2 >= 0, got {l2}')
    mean, sd = x.mean(axis=0), x.std(axis=0)
    if np.any(sd <= 0.0):
        raise ValueError(f'expected features that vary, got constant columns '
                         f'{np.flatnonzero(sd <= 0.0).tolist()}')
    design = np.column_stack([np.ones(len(x)), (x - mean) / sd])
    penalty = l2 * np.eye(design.shape[1])
    penalty[0, 0] = 0.0
    w = np.zeros(design.shape[1])
    for _ in range(max_iter):
        p = 1.0 / (1.0 + np.exp(-design @ w))
        hessian = design.T @ (design * (p * (1.0 - p))[:, None]) + penalty
        step = np.linalg.solve(hessian + 1e-12 * np.eye(len(w)),
                               design.T @ (o - p) - penalty @ w)
        w += step
        if np.abs(step).max() < 1e-10:
            break
    weights = w[1:] / sd
    return float(w[0] - weights @ mean), weights


def logistic(features: ArrayLike, intercept: float, weights: ArrayLike
             ) -> NDArray[np.float64]:
    """(n,) 1 / (1 + exp(-(intercept + features @ weights))) of (n, k) features."""
    z = intercept + np.asarray(features, dtype=np.float64) @ np.asarray(weights, float)
    return 1.0 / (1.0 + np.exp(-z))


def grouped_folds(groups: ArrayLike, folds: int = 5, rng: np.random.Generator | None = None
                  ) -> NDArray[np.int64]:
    """(n,) fold of each row: the distinct groups (heaps, sorted) dealt at random into
    ``folds`` folds (``rng``'s permutation; seed 0 when None), every row with its group's.

    Raises
    ------
    ValueError
        ``folds`` not an integer in [2, number of groups].
    """
    names, index = np.unique(np.asarray(groups).reshape(-1), return_inverse=True)
    if isinstance(folds, bool) or int(folds) != folds or not 2 <= folds <= len(names):
        raise ValueError(f'expected 2 <= folds <= {len(names)} groups, got {folds!r}')
    rng = np.random.default_rng(0) if rng is None else rng
    return (rng.permutation(len(names)) % int(folds))[index]


def grouped_cv_logistic(features: ArrayLike, outcome: ArrayLike, groups: ArrayLike,
                        folds: int = 5, rng: np.random.Generator | None = None,
                        l2: float = 0.01) -> NDArray[np.float64]:
    """(n,) out-of-fold probabilities of :func:`logistic_fit`: the groups (heaps) are
    dealt at random into ``folds`` folds; each fold is predicted by the fit on the
    others, so no heap is scored by a model that saw it."""
    x, o = _check_design(features, outcome)
    g = np.asarray(groups).reshape(-1)
    if len(g) != len(x):
        raise ValueError(f'expected a group per grasp, got {len(g)} for {len(x)}')
    fold = grouped_folds(g, folds, rng)
    out = np.zeros(len(x))
    for k in range(int(folds)):
        test = fold == k
        b, w = logistic_fit(x[~test], o[~test], l2)
        out[test] = logistic(x[test], b, w)
    return out
