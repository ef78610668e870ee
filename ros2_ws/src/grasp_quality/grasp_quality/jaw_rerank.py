"""The jaws' best candidates reranked by boosted trees on what the points show at the grasp.

The robust jaw quality of :mod:`grasp_quality.observed` ranks executed jaw grasps at AUC
0.78 on its fit rows; trees (:mod:`grasp_quality.boosted`) on the quality and the 17
diagnostics of :func:`grasp_quality.observed_features.jaw_features` at the nominal grasp
rank them at 0.83 out of fold (docs/results/grasp_calibration_points12). Only each
object's refined candidates (the ``refine_count`` best by the robust quality) are
rescored: they are the grasps the trees were fitted on (each object's best, executed) and
the diagnostics cost a line profile per grasp.

The committed model (``jaw_rerank.json`` beside this module) is fitted by
``python -m grasp_quality.jaw_rerank fit --csv ROWS.csv --out FILE`` on the rows of
``push_experiment.grasp_calibration fit --features``.
"""

import argparse
import csv
import functools
import json
import pathlib

from grasp_quality import boosted
from grasp_quality.heightmap import HeightMap
from grasp_quality.observed import Candidates
from grasp_quality.observed_features import JAW_FEATURES, jaw_features
import numpy as np
from numpy.typing import NDArray
from push_core.gripper import ParallelJawGripper

#: The diagnostics the trees read, in column order after the robust quality.
FEATURES = JAW_FEATURES
#: The trees' inputs: the robust quality before the jaw map, then :data:`FEATURES`.
INPUTS = ('quality',) + FEATURES
#: The fit's settings (docs/results/grasp_calibration_points12/PLAN.md).
FIT_SETTINGS = {'depth': 3, 'rounds': 200, 'rate': 0.05, 'bins': 32, 'l2': 1.0,
                'min_hessian': 1.0}
MODEL_PATH = pathlib.Path(__file__).with_name('jaw_rerank.json')


@functools.lru_cache(maxsize=1)
def default_model() -> dict:
    """The committed model (read once, :func:`grasp_quality.boosted.prepared`)."""
    model = json.loads(MODEL_PATH.read_text())
    check_model(model)
    return boosted.prepared(model)


def check_model(model: dict) -> None:
    """ValueError unless ``model`` is a trees model over :data:`INPUTS`."""
    if not isinstance(model, dict) or tuple(model.get('features', ())) != INPUTS:
        raise ValueError(f'expected a jaw rerank model over the inputs {INPUTS}, got '
                         f'{model.get("features") if isinstance(model, dict) else model!r}')
    for key in ('edges', 'base', 'feature', 'cut', 'leaf', 'depth'):
        if key not in model:
            raise ValueError(f'expected a jaw rerank model with {key!r}')


def inputs(hm: HeightMap, index: int, grasps: Candidates, quality: NDArray,
           gripper: ParallelJawGripper, mass: float, com: NDArray) -> NDArray[np.float64]:
    """(n, 18) the trees' inputs of jaw grasps on object ``index``."""
    f = jaw_features(hm, index, grasps, gripper, mass, com)
    return np.column_stack([np.asarray(quality, dtype=np.float64)]
                           + [f[name] for name in FEATURES])


def rerank(hm: HeightMap, index: int, grasps: Candidates, quality: NDArray,
           refine_count: int, gripper: ParallelJawGripper, mass: float, com: NDArray,
           model: dict) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(rows, probability): the object's ``refine_count`` best candidates by ``quality``
    (those above 0) and the trees' success probability of each."""
    quality = np.asarray(quality, dtype=np.float64)
    order = np.argsort(-quality, kind='stable')[:refine_count]
    rows = order[quality[order] > 0.0]
    if len(rows) == 0:
        return rows, np.zeros(0)
    top = Candidates(grasps.positions[rows], grasps.frames[rows], grasps.widths[rows])
    x = inputs(hm, index, top, quality[rows], gripper, mass, com)
    return rows, boosted.probability(model, x)


def read_fit_rows(paths: list) -> tuple[NDArray, NDArray, NDArray]:
    """(x, outcome, heap) of the observed jaw rows of fit CSVs with the ``f_`` columns."""
    x, y, heap = [], [], []
    for path in paths:
        with open(path, newline='') as f:
            for r in csv.DictReader(f):
                if r['source'] != 'observed' or r['gripper'] != 'parallel_jaw':
                    continue
                if r['phase'] != 'fit':
                    raise ValueError(f'expected fit rows only, got phase {r["phase"]!r}')
                x.append([float(r['predicted_quality'])]
                         + [float(r[f'f_{k}']) if r[f'f_{k}'] != '' else np.nan
                            for k in FEATURES])
                y.append(int(r['outcome']))
                heap.append(int(r['heap_id']))
    if not x:
        raise ValueError(f'expected observed jaw rows in {paths}')
    return np.array(x), np.array(y), np.array(heap)


def grouped_cv(x: NDArray, y: NDArray, groups: NDArray, folds: int = 5, seed: int = 0
               ) -> NDArray[np.float64]:
    """Out-of-fold probabilities, the folds drawn over ``groups`` (heaps) with ``seed``
    (:func:`grasp_quality.calibration.grouped_folds`)."""
    from grasp_quality.calibration import grouped_folds
    fold = grouped_folds(groups, folds, np.random.default_rng(seed))
    out = np.zeros(len(y))
    for k in range(folds):
        model = boosted.fit(x[fold != k], y[fold != k], INPUTS, **FIT_SETTINGS)
        out[fold == k] = boosted.probability(model, x[fold == k])
    return out


def main(argv=None) -> int:
    from grasp_quality.calibration import expected_calibration_error, roc_auc
    parser = argparse.ArgumentParser(description='Fit the jaw rerank trees on fit rows.')
    parser.add_argument('phase', choices=('fit',))
    parser.add_argument('--csv', nargs='+', required=True, help='fit CSVs (--features)')
    parser.add_argument('--out', required=True, help='model JSON to write')
    parser.add_argument('--report', help='JSON of the fit: rows, out-of-fold AUC and ECE')
    args = parser.parse_args(argv)
    x, y, heap = read_fit_rows(args.csv)
    model = boosted.fit(x, y, INPUTS, **FIT_SETTINGS)
    pathlib.Path(args.out).write_text(json.dumps(model, separators=(',', ':')) + '\n')
    report = {'csv': [pathlib.Path(p).name for p in args.csv], 'grasps': int(len(y)),
              'heaps': int(len(np.unique(heap))), 'success': round(float(y.mean()), 4),
              'settings': FIT_SETTINGS, 'model_auc': round(roc_auc(x[:, 0], y), 4),
              'out_of_fold': []}
    for seed in (0, 1):
        p = grouped_cv(x, y, heap, seed=seed)
        report['out_of_fold'].append({'fold_seed': seed, 'auc': round(roc_auc(p, y), 4),
                                      'ece': round(expected_calibration_error(p, y), 4)})
    text = json.dumps(report, indent=1) + '\n'
    if args.report:
        pathlib.Path(args.report).write_text(text)
    print(text, end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
