"""Gradient-boosted depth-limited trees for a success probability (logistic loss), numpy only.

The model that reranks the jaws' best candidates (:mod:`grasp_quality.jaw_rerank`) is
fitted here on executed grasps. Histogram trees as in LightGBM (Ke et al. 2017) and
XGBoost (Chen and Guestrin 2016): every feature is cut into at most ``bins`` quantile
bins on the fit rows, NaN is a bin of its own below every value (a NaN always takes the
left branch), every tree is complete to ``depth`` (a node that cannot split passes all
its rows left) and its leaves carry Newton steps ``-G / (H + l2)`` shrunk by ``rate``.

A model is a plain dict of lists (JSON): ``features`` (names, in column order),
``edges`` (per feature, the ascending cut values: a value goes right of cut ``j`` when
it is above ``edges[j]``), ``base`` (the starting log-odds), ``feature`` / ``cut``
(``(trees, 2**depth - 1)`` node arrays, heap order) and ``leaf``
(``(trees, 2**depth)``).
"""

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _edges(column: NDArray, bins: int) -> NDArray[np.float64]:
    """Ascending distinct cut values: the interior quantiles of the finite values."""
    finite = column[np.isfinite(column)]
    if len(finite) == 0:
        return np.zeros(0)
    q = np.quantile(finite, np.linspace(0.0, 1.0, bins + 1)[1:-1])
    cuts = np.unique(q)
    return cuts[cuts < finite.max()]


def binned(model: dict, x: ArrayLike) -> NDArray[np.int64]:
    """(n, f) int bin of each value: 0 for NaN, else 1 + the number of cuts below it."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != len(model['features']):
        raise ValueError(f'expected an (n, {len(model["features"])}) feature array, got '
                         f'shape {x.shape}')
    out = np.zeros(x.shape, dtype=np.int64)
    for j, cuts in enumerate(model['edges']):
        col = x[:, j]
        ok = ~np.isnan(col)
        out[ok, j] = 1 + np.searchsorted(np.asarray(cuts, dtype=np.float64), col[ok])
    return out


def fit(x: ArrayLike, y: ArrayLike, features: Sequence[str], depth: int = 3,
        rounds: int = 200, rate: float = 0.05, bins: int = 32, l2: float = 1.0,
        min_hessian: float = 1.0) -> dict:
    """Fit the trees to outcomes ``y`` (0/1) of rows ``x`` (n, f) named ``features``.

    A split must leave each side at least ``min_hessian`` of the loss's curvature
    (p (1 - p) summed), so that no leaf rests on a handful of rows.

    Raises
    ------
    ValueError
        Shapes that do not match, outcomes other than 0/1 or of one class only, a
        parameter out of range.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or len(x) != len(y) or x.shape[1] != len(features):
        raise ValueError(f'expected x (n, {len(features)}) and y (n,), got {x.shape} and '
                         f'{y.shape}')
    if not np.isin(y, (0.0, 1.0)).all() or len(np.unique(y)) != 2:
        raise ValueError('expected outcomes of 0 and 1, both present')
    if depth < 1 or rounds < 1 or not 0.0 < rate <= 1.0 or bins < 2 or l2 < 0.0:
        raise ValueError(f'expected depth >= 1, rounds >= 1, rate in (0, 1], bins >= 2, '
                         f'l2 >= 0; got {depth}, {rounds}, {rate}, {bins}, {l2}')
    n, f = x.shape
    model = {'features': list(features),
             'edges': [_edges(x[:, j], bins).tolist() for j in range(f)],
             'depth': int(depth)}
    xb = binned(model, x)
    width = int(xb.max()) + 1
    mean = float(np.clip(y.mean(), 1e-6, 1 - 1e-6))
    base = float(np.log(mean / (1 - mean)))
    score = np.full(n, base)
    inner, leaves = 2 ** depth - 1, 2 ** depth
    feats = np.zeros((rounds, inner), dtype=np.int64)
    cuts = np.full((rounds, inner), width, dtype=np.int64)   # width: nothing goes right
    leaf = np.zeros((rounds, leaves))
    offsets = np.arange(f) * width
    for t in range(rounds):
        p = 1.0 / (1.0 + np.exp(-score))
        g, h = p - y, p * (1.0 - p)
        node = np.zeros(n, dtype=np.int64)       # index within the level
        for level in range(depth):
            count = 2 ** level
            first = count - 1                     # heap index of the level's first node
            idx = (node[:, None] * (f * width) + offsets[None, :] + xb).ravel()
            size = count * f * width
            gh = np.bincount(idx, np.repeat(g, f), size).reshape(count, f, width)
            hh = np.bincount(idx, np.repeat(h, f), size).reshape(count, f, width)
            gl, hl = np.cumsum(gh, axis=2)[:, :, :-1], np.cumsum(hh, axis=2)[:, :, :-1]
            gt, ht = gh.sum(axis=2)[:, :1, None], hh.sum(axis=2)[:, :1, None]
            gr, hr = gt - gl, ht - hl
            gain = gl ** 2 / (hl + l2) + gr ** 2 / (hr + l2) - gt ** 2 / (ht + l2)
            gain[(hl < min_hessian) | (hr < min_hessian)] = -np.inf
            flat = gain.reshape(count, -1)
            best = np.argmax(flat, axis=1)
            ok = flat[np.arange(count), best] > 1e-12
            bf, bc = best // (width - 1), best % (width - 1)
            feats[t, first:first + count] = np.where(ok, bf, 0)
            cuts[t, first:first + count] = np.where(ok, bc, width)
            go = xb[np.arange(n), feats[t, first + node]] > cuts[t, first + node]
            node = 2 * node + go
        gs = np.bincount(node, g, leaves)
        hs = np.bincount(node, h, leaves)
        leaf[t] = -rate * gs / (hs + l2)
        score += leaf[t, node]
    model.update(base=base, feature=feats.tolist(), cut=cuts.tolist(), leaf=leaf.tolist())
    return model


def prepared(model: dict) -> dict:
    """``model`` with its lists as numpy arrays (what :func:`log_odds` would convert on
    every call); the same predictions."""
    out = dict(model)
    out['edges'] = [np.asarray(c, dtype=np.float64) for c in model['edges']]
    for key, kind in (('feature', np.int64), ('cut', np.int64), ('leaf', np.float64)):
        out[key] = np.asarray(model[key], dtype=kind)
    return out


def log_odds(model: dict, x: ArrayLike) -> NDArray[np.float64]:
    """(n,) the trees' summed log-odds of rows ``x`` (n, f), every tree at once."""
    xb = binned(model, x)
    feats = np.asarray(model['feature'], dtype=np.int64)
    cuts = np.asarray(model['cut'], dtype=np.int64)
    leaf = np.asarray(model['leaf'], dtype=np.float64)
    trees = len(leaf)
    n = len(xb)
    node = np.zeros((n, trees), dtype=np.int64)
    t = np.arange(trees)[None, :]
    rows = np.arange(n)[:, None]
    for level in range(int(model['depth'])):
        heap = 2 ** level - 1 + node
        go = xb[rows, feats[t, heap]] > cuts[t, heap]
        node = 2 * node + go
    return model['base'] + leaf[t, node].sum(axis=1)


def probability(model: dict, x: ArrayLike) -> NDArray[np.float64]:
    """(n,) predicted success probability of rows ``x`` (n, f)."""
    return 1.0 / (1.0 + np.exp(-log_odds(model, x)))
