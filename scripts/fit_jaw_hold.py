"""Fit the jaws' hold model of the points model on executed fit grasps (issue 24).

Reads fit CSVs of ``push_experiment.grasp_calibration fit --features`` made with the
second pass's points model, whose logged jaw quality is the robust quality times the
hold fraction h / (h + r) (h the side from the finger tip, or the floor, up to the local
top on the jaw line: ``f_local_top`` - max(``f_tip_height``, 0); r the pad radius). The
robust quality q is recovered from it. Then, by heap (5 folds dealt at random, 5
deals), the out-of-fold AUC of:

- ``second_pass``: the logged quality (q times the hold fraction) as it is;
- ``robust_quality``: q alone;
- ``features``: a logistic model over ``grasp_quality.jaw_hold.HOLD_FEATURES``;
- ``features_times_q``: q times that model;
- ``adopted``: a logistic model over ln q and the features (``jaw_hold``'s form).

and the adopted model's coefficients fitted on every row (what
``grasp_quality.jaw_hold.JAW_HOLD_MODEL`` holds). For suction, on CSVs of the current
seal (``--suction-csv``), the same out-of-fold AUC of a logistic model over ln q alone
and over ln q with each of a few seal features, to see whether they beat the seal.

    python scripts/fit_jaw_hold.py --csv A.csv B.csv --suction-csv B.csv --out FILE
"""

import argparse
import csv
import json
import pathlib

from grasp_quality.calibration import grouped_cv_logistic, logistic_fit, roc_auc
from grasp_quality.jaw_hold import HOLD_FEATURES
import numpy as np
from push_core.gripper import ParallelJawGripper

#: Deals of heaps into folds, and folds.
DEALS, FOLDS = 5, 5
#: Smallest robust quality in ln q (the refined quality's step is 1/32).
Q_FLOOR = 1e-2
#: Seal features tried beside ln q for suction (``f_`` columns).
SUCTION_SETS = (('rim_strain',), ('quadric_flatness',), ('tilt',),
                ('rim_strain', 'quadric_flatness', 'tilt'))


def rows_of(paths, gripper):
    out = []
    for path in paths:
        with open(path, newline='') as f:
            out += [r for r in csv.DictReader(f)
                    if r['source'] == 'observed' and r['gripper'] == gripper]
    return out


def column(rows, name):
    return np.array([float(r[name]) for r in rows])


def robust_quality(rows, radius):
    """(q, hold fraction) of second-pass jaw rows."""
    side = np.maximum(column(rows, 'f_local_top')
                      - np.maximum(column(rows, 'f_tip_height'), 0.0), 0.0)
    hold = side / (side + radius)
    q = np.where(hold > 0, column(rows, 'predicted_quality') / np.maximum(hold, 1e-12), 0)
    return np.clip(q, 0.0, 1.0), hold


def cv_auc(x, y, heaps, transform=None):
    """Mean out-of-fold AUC over :data:`DEALS` deals (``transform`` of the
    probabilities first)."""
    aucs = []
    for deal in range(DEALS):
        p = grouped_cv_logistic(x, y, heaps, FOLDS, np.random.default_rng(deal))
        aucs.append(roc_auc(p if transform is None else transform(p), y))
    return round(float(np.mean(aucs)), 4)


def jaw_section(paths):
    rows = rows_of(paths, 'parallel_jaw')
    y = column(rows, 'outcome')
    heaps = column(rows, 'heap_id').astype(int)
    q, hold = robust_quality(rows, ParallelJawGripper().finger_radius)
    f = np.column_stack([column(rows, f'f_{n}') for n in HOLD_FEATURES])
    logq = np.log(np.maximum(q, Q_FLOOR))[:, None]
    adopted = np.hstack([logq, f])
    b, w = logistic_fit(adopted, y)
    return {
        'n': len(rows), 'heaps': len(set(heaps.tolist())), 'success_rate': float(y.mean()),
        'auc_in_sample': {'second_pass': round(roc_auc(column(rows, 'predicted_quality'), y), 4),
                          'robust_quality': round(roc_auc(q, y), 4),
                          'hold_fraction': round(roc_auc(hold, y), 4)},
        'auc_heap_cv': {'robust_quality': cv_auc(logq, y, heaps),
                        'features': cv_auc(f, y, heaps),
                        'features_times_q': cv_auc(f, y, heaps, lambda p: p * q),
                        'adopted': cv_auc(adopted, y, heaps)},
        'model': {'intercept': round(b, 6), 'log_quality': round(float(w[0]), 6),
                  'weights': [round(float(v), 6) for v in w[1:]],
                  'features': list(HOLD_FEATURES)}}


def suction_section(paths):
    rows = rows_of(paths, 'suction')
    y = column(rows, 'outcome')
    heaps = column(rows, 'heap_id').astype(int)
    q = column(rows, 'predicted_quality')
    logq = np.log(np.maximum(q, Q_FLOOR))[:, None]
    out = {'n': len(rows), 'auc_in_sample_seal': round(roc_auc(q, y), 4),
           'auc_heap_cv': {'seal': cv_auc(logq, y, heaps)}}
    for names in SUCTION_SETS:
        f = np.column_stack([column(rows, f'f_{n}') for n in names])
        out['auc_heap_cv']['seal+' + '+'.join(names)] = cv_auc(np.hstack([logq, f]), y, heaps)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--csv', nargs='+', required=True, help='second-pass fit CSVs')
    parser.add_argument('--suction-csv', nargs='*', default=[],
                        help='fit CSVs of the current seal')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    result = {'csv': [pathlib.Path(p).name for p in args.csv], 'folds': FOLDS,
              'deals': DEALS, 'parallel_jaw': jaw_section(args.csv)}
    if args.suction_csv:
        result['suction_csv'] = [pathlib.Path(p).name for p in args.suction_csv]
        result['suction'] = suction_section(args.suction_csv)
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1) + '\n')
    print(json.dumps(result, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
