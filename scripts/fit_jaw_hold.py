"""Fit the jaws' hold model of the points model on executed fit grasps (issue 24).

Two kinds of fit CSVs of ``push_experiment.grasp_calibration fit --features``:

``--current-csv``: made with the current points model, which logs the hold model's
inputs for every jaw grasp (``f_hold_q``, the robust quality q, and ``f_hold_free``, the
collision-free fraction c; the model is P = c hold(q / c)). By heap (as below), the
out-of-fold AUC of the logged quality (the current model, identity maps) against the
refit (``adopted``: a logistic model over ln(q / c) and the features, times c), with
each of a few other logged features added (``EXTRA_FEATURES``), a linear model of every
logged diagnostic (``every_logged_feature``; for suction too), and the refit's
coefficients on every row. With ``--rescore-csv``, those rows again with every jaw
grasp's ``predicted_quality`` the refit model's P (from the logged q, c and features;
other rows as they are): fit rows for the calibration maps of the refit model.

``--csv``: made with the second pass's points model, whose logged jaw quality is the
robust quality times the hold fraction h / (h + r) (h the side from the finger tip, or
the floor, up to the local top on the jaw line: ``f_local_top`` - max(``f_tip_height``,
0); r the pad radius). The robust quality q is recovered from it. Then, by heap (5 folds
dealt at random, 5 deals), the out-of-fold AUC of:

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
    python scripts/fit_jaw_hold.py --current-csv C.csv --out FILE [--rescore-csv OUT]
"""

import argparse
import csv
import json
import pathlib

from grasp_quality.calibration import grouped_cv_logistic, logistic_fit, roc_auc
from grasp_quality.jaw_hold import free_scaled_probability, HOLD_FEATURES, JawHoldModel
import numpy as np
from push_core.gripper import ParallelJawGripper

#: Deals of heaps into folds, and folds.
DEALS, FOLDS = 5, 5
#: Smallest robust quality in ln q (the refined quality's step is 1/32).
Q_FLOOR = 1e-2
#: Seal features tried beside ln q for suction (``f_`` columns).
SUCTION_SETS = (('rim_strain',), ('quadric_flatness',), ('tilt',),
                ('rim_strain', 'quadric_flatness', 'tilt'))
#: Other jaw diagnostics tried beside the hold model's features (``f_`` columns).
EXTRA_FEATURES = ('normal_angle', 'edge_slope', 'unseen_fraction', 'profile_tilt',
                  'contact_wall', 'tip_height')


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


def current_section(paths):
    """The hold model refit on rows of the current model (module docstring)."""
    rows = [r for r in rows_of(paths, 'parallel_jaw') if float(r['f_hold_free']) > 0.0
            and all(np.isfinite(float(r[f'f_{n}'])) for n in HOLD_FEATURES)]
    y = column(rows, 'outcome')
    heaps = column(rows, 'heap_id').astype(int)
    free = column(rows, 'f_hold_free')
    q = np.clip(column(rows, 'f_hold_q') / free, 0.0, 1.0)
    f = np.column_stack([column(rows, f'f_{n}') for n in HOLD_FEATURES])
    adopted = np.hstack([np.log(np.maximum(q, Q_FLOOR))[:, None], f])
    times_free = (lambda p: p * free)
    cv = {'current_model': round(roc_auc(column(rows, 'predicted_quality'), y), 4),
          'robust_quality_times_free': round(roc_auc(q * free, y), 4),
          'adopted': cv_auc(adopted, y, heaps, times_free)}
    for name in EXTRA_FEATURES:
        extra = column(rows, f'f_{name}')
        if np.all(np.isfinite(extra)):
            cv[f'adopted+{name}'] = cv_auc(np.hstack([adopted, extra[:, None]]), y, heaps,
                                           times_free)
    cv['every_logged_feature'] = cv_auc(_logged(rows), y, heaps)
    b, w = logistic_fit(adopted, y)
    return {'n': len(rows), 'heaps': len(set(heaps.tolist())), 'success_rate': float(y.mean()),
            'free_below_1': int((free < 1.0).sum()),
            'auc': cv, 'auc_note': 'current_model and robust_quality_times_free in sample '
                                   '(nothing fitted); the others out of fold by heap',
            'model': {'intercept': round(b, 6), 'log_quality': round(float(w[0]), 6),
                      'weights': [round(float(v), 6) for v in w[1:]],
                      'features': list(HOLD_FEATURES)}}


def _logged(rows) -> np.ndarray:
    """(n, k) every ``f_`` column finite in all ``rows``, standardised, with ln of the
    logged quality: how much a linear model of all the diagnostics could rank."""
    names = [k for k in rows[0] if k.startswith('f_') and all(r[k] != '' for r in rows)
             and np.all(np.isfinite(column(rows, k)))]
    x = np.column_stack([column(rows, k) for k in names]
                        + [np.log(np.maximum(column(rows, 'predicted_quality'), Q_FLOOR))])
    return (x - x.mean(axis=0)) / np.maximum(x.std(axis=0), 1e-12)


def current_suction_section(paths):
    """Suction rows of the current model: the logged quality's AUC, and the
    out-of-fold AUC of a linear model of every logged diagnostic with it."""
    rows = rows_of(paths, 'suction')
    y = column(rows, 'outcome')
    heaps = column(rows, 'heap_id').astype(int)
    return {'n': len(rows), 'success_rate': float(y.mean()),
            'auc': {'current_model': round(roc_auc(column(rows, 'predicted_quality'), y), 4),
                    'every_logged_feature': cv_auc(_logged(rows), y, heaps)}}


def rescore(paths, model: dict, out: str) -> int:
    """Write ``paths``' rows to ``out`` with each jaw row's predicted quality the hold
    model ``model``'s P = c hold(q / c); returns the rows rescored."""
    hold = JawHoldModel(model['intercept'], model['log_quality'], tuple(model['weights']))
    rows, columns = [], None
    for path in paths:
        with open(path, newline='') as f:
            reader = csv.DictReader(f)
            columns = columns or reader.fieldnames
            rows += list(reader)
    jaw = [r for r in rows if r['source'] == 'observed' and r['gripper'] == 'parallel_jaw']
    if jaw:
        p = free_scaled_probability(
            column(jaw, 'f_hold_q'), column(jaw, 'f_hold_free'),
            np.column_stack([column(jaw, f'f_{n}') for n in HOLD_FEATURES]), hold)
        for r, v in zip(jaw, p):
            r['predicted_quality'] = round(float(v), 6)
    with open(out, 'w', newline='') as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(rows)
    return len(jaw)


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
    parser.add_argument('--csv', nargs='*', default=[], help='second-pass fit CSVs')
    parser.add_argument('--current-csv', nargs='*', default=[],
                        help='fit CSVs of the current model (f_hold_q, f_hold_free)')
    parser.add_argument('--rescore-csv', help='with --current-csv: its rows rescored by '
                        'the refit model')
    parser.add_argument('--suction-csv', nargs='*', default=[],
                        help='fit CSVs of the current seal')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    if not args.csv and not args.current_csv:
        parser.error('expected --csv or --current-csv')
    result = {'folds': FOLDS, 'deals': DEALS}
    if args.csv:
        result.update(csv=[pathlib.Path(p).name for p in args.csv],
                      parallel_jaw=jaw_section(args.csv))
    if args.current_csv:
        result.update(current_csv=[pathlib.Path(p).name for p in args.current_csv],
                      parallel_jaw_current=current_section(args.current_csv),
                      suction_current=current_suction_section(args.current_csv))
    if args.suction_csv:
        result['suction_csv'] = [pathlib.Path(p).name for p in args.suction_csv]
        result['suction'] = suction_section(args.suction_csv)
    if args.rescore_csv and args.current_csv:
        result['rescored_rows'] = rescore(args.current_csv,
                                          result['parallel_jaw_current']['model'],
                                          args.rescore_csv)
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1) + '\n')
    print(json.dumps(result, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
