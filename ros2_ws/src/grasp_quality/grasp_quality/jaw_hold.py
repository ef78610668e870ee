"""Whether a jaw grasp on observed points holds through the lift: a logistic model of
what the points show at the pads, fitted on executed grasps (issue 24, third pass).

The camera sees no side below an object's silhouette, so the friction cone at the
contacts (the robust quality of :mod:`grasp_quality.observed`) cannot tell a pinch on a
tall vertical side from one on a rounded rim the pads squeeze out: among the best
grasps executed on fit heaps its AUC was 0.53
(docs/results/grasp_calibration_points4/jaw_hold.json). What the points do show at the
grasp height separates them better: how wide the object's observed points are where
the pad centres are (``seen_width_centre``), how deep the pads are below the object's
top on the jaw line (``depth_below_top``) and how tall it is there (``local_top``).

The success probability of a jaw grasp of robust quality q > 0 is

    P = 1 / (1 + exp(-(b + a ln q + w . f)))

(the odds are q^a times exp(b + w . f): the learned term multiplies the robust
quality's odds); q = 0 (no closure, or a collision) stays 0. The coefficients are
fitted by :func:`grasp_quality.calibration.logistic_fit` on executed grasps of fit heaps
(``scripts/fit_jaw_hold.py``); the isotonic map of ``evaluate.QualityParams.
jaw_calibration`` then calibrates P on other fit heaps.
"""

from dataclasses import dataclass

from grasp_quality.heightmap import HeightMap
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.gripper import ParallelJawGripper

#: The features, in the order of :attr:`JawHoldModel.weights` (all m).
HOLD_FEATURES = ('seen_width_centre', 'depth_below_top', 'local_top')


@dataclass(frozen=True)
class JawHoldModel:
    """Coefficients of the module's logistic model: ``intercept`` b, ``log_quality``
    a (per unit of ln q), ``weights`` w (per m of each of :data:`HOLD_FEATURES`)."""

    intercept: float
    log_quality: float
    weights: tuple

    def __post_init__(self):
        values = np.asarray((self.intercept, self.log_quality, *self.weights), float)
        if len(self.weights) != len(HOLD_FEATURES) or not np.all(np.isfinite(values)):
            raise ValueError(f'expected a finite intercept, log_quality and '
                             f'{len(HOLD_FEATURES)} weights, got {self!r}')
        if not self.log_quality > 0.0:
            raise ValueError(f'expected log_quality > 0 (P rises with q), got '
                             f'{self.log_quality}')


#: Fitted on 907 executed jaw grasps of fit heaps 400..599 and 1000..1099 of seed 2026
#: (docs/results/grasp_calibration_points4/jaw_hold.json, ``scripts/fit_jaw_hold.py``;
#: heap-CV AUC 0.734; on the same grasps the hold fraction it replaces ranks at 0.633,
#: q alone at 0.532). Deep pads on a tall object, wide where they press, hold.
JAW_HOLD_MODEL = JawHoldModel(intercept=-0.457528, log_quality=0.575192,
                              weights=(38.884666, 77.542036, -27.894577))


def run_extent(mask: NDArray, step: float) -> NDArray[np.float64]:
    """(n,) extent (first to last True, m) of each row of an (n, k) bool mask, 0 if
    none."""
    k = mask.shape[1]
    first = np.argmax(mask, axis=1)
    last = k - 1 - np.argmax(mask[:, ::-1], axis=1)
    return np.where(mask.any(axis=1), (last - first + 1) * step, 0.0)


def line_profile(hm: HeightMap, centres: NDArray, axis_xy: NDArray, half: float
                 ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Cells along each jaw line: offsets s (k,), observed surface (n, k) (NaN: no
    point), occupied (n, k) and label (n, k), one sample per cell pitch."""
    s = np.arange(-half, half + 0.5 * hm.pitch, hm.pitch)
    xy = centres[:, None, :2] + s[None, :, None] * axis_xy[:, None, :]
    surface, occupied, label = hm.sample(xy, 'surface', 'occupied', 'label')
    return s, surface, occupied, label


def hold_features(hm: HeightMap, index: int, centres: ArrayLike, axis_xy: ArrayLike,
                  gripper: ParallelJawGripper) -> NDArray[np.float64]:
    """(n, 3) :data:`HOLD_FEATURES` of jaw grasps on object ``index``: on the jaw line
    (the full opening about each centre), the extent of the object's observed points
    at or above the pad centre's height, the highest of them minus that height, and
    the highest itself; NaN where the line meets none of the object's points.

    Parameters
    ----------
    centres : (n, 3) float, m, bin frame (pad centres)
    axis_xy : (n, 2) float, unit horizontal jaw axes
    """
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    a = np.asarray(axis_xy, dtype=np.float64).reshape(-1, 2)
    if len(c) != len(a):
        raise ValueError(f'expected an axis per centre, got {len(a)} for {len(c)}')
    _, surf, _, lab = line_profile(hm, c, a, 0.5 * gripper.max_width)
    h = np.where((lab == index) & np.isfinite(surf), surf, -np.inf)
    z = c[:, 2]
    width = run_extent(h >= z[:, None], hm.pitch)
    top = h.max(axis=1) if h.shape[1] else np.full(len(c), -np.inf)
    top = np.where(np.isfinite(top), top, np.nan)
    return np.column_stack([width, top - z, top])


def hold_probability(quality: ArrayLike, features: ArrayLike,
                     model: JawHoldModel = JAW_HOLD_MODEL) -> NDArray[np.float64]:
    """(n,) success probability of jaw grasps of robust quality ``quality`` (n,) and
    :func:`hold_features` ``features`` (n, 3) (module docstring); 0 where the quality
    is 0 or a feature is NaN (the jaw line meets none of the object's points)."""
    q = np.asarray(quality, dtype=np.float64).reshape(-1)
    f = np.asarray(features, dtype=np.float64).reshape(len(q), len(HOLD_FEATURES))
    ok = (q > 0.0) & np.all(np.isfinite(f), axis=1)
    z = (model.intercept + model.log_quality * np.log(np.where(ok, q, 1.0))
         + np.nan_to_num(f) @ np.asarray(model.weights, dtype=np.float64))
    return np.where(ok, 1.0 / (1.0 + np.exp(-z)), 0.0)


def free_scaled_probability(quality: ArrayLike, free: ArrayLike, features: ArrayLike,
                            model: JawHoldModel = JAW_HOLD_MODEL) -> NDArray[np.float64]:
    """(n,) P = c hold(q / c) of jaw grasps whose samples are a fraction ``free`` (c, n,)
    free of collisions and the floor, with robust quality ``quality`` (q, n,) over all
    samples (``grasp_quality.observed.jaw_quality``); 0 where c is 0."""
    q = np.asarray(quality, dtype=np.float64).reshape(-1)
    c = np.asarray(free, dtype=np.float64).reshape(-1)
    held = hold_probability(q / np.maximum(c, 1e-12), features, model)
    return np.where(c > 0.0, c * held, 0.0)
