"""The jaw rerank trees against the robust quality on the same executed jaw grasps
(docs/results/grasp_calibration_points12; not in its PLAN.md, added after the held-out run).

The held-out rows' ``predicted_quality`` is the trees' probability (the run reranked);
the robust quality P those grasps had is not logged, but its inputs are (``f_hold_q``,
``f_hold_free``: q and c re-sampled with 64 samples; the seen width, depth below the top
and local top: ``jaw_hold.HOLD_FEATURES``), so P is recomputed as
``jaw_hold.free_scaled_probability`` and put through the jaw map. How close that
recomputation is: on fit rows, where the exact P is logged.

    python scripts/rerank_heldout.py --heldout HELDOUT.csv --fit FIT.csv --out FILE
"""

import argparse
import json

from grasp_quality.calibration import calibrated, calibration_summary, roc_auc
from grasp_quality.grippers import POINTS_JAW_CALIBRATION
from grasp_quality.jaw_hold import free_scaled_probability
import numpy as np
from push_experiment.grasp_calibration import read_rows


def jaw_rows(path: str) -> list:
    """The observed jaw rows of a trials CSV, numbers parsed (``f_`` blanks NaN)."""
    return [r for r in read_rows(path)
            if r['source'] == 'observed' and r['gripper'] == 'parallel_jaw']


def column(rows: list, name: str) -> np.ndarray:
    return np.array([r[name] for r in rows], dtype=np.float64)


def recomputed(rows: list) -> np.ndarray:
    """P of each row from its logged hold inputs (0 where one is missing)."""
    feats = np.column_stack([column(rows, f'f_{k}') for k in
                             ('seen_width_centre', 'depth_below_top', 'local_top')])
    q, c = column(rows, 'f_hold_q'), column(rows, 'f_hold_free')
    ok = np.isfinite(q) & np.isfinite(c)
    return np.where(ok, free_scaled_probability(np.nan_to_num(q), np.nan_to_num(c), feats),
                    0.0)


def brief(predicted, outcome) -> dict:
    s = calibration_summary(predicted, outcome)
    return {k: round(float(s[k]), 4) for k in ('auc', 'ece', 'brier', 'mean_predicted')}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heldout', required=True)
    parser.add_argument('--fit', required=True)
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    held, fit = jaw_rows(args.heldout), jaw_rows(args.fit)
    y_h, y_f = column(held, 'outcome'), column(fit, 'outcome')
    p_h = recomputed(held)
    out = {
        'heldout': {'csv': args.heldout, 'grasps': len(held),
                    'success': round(float(y_h.mean()), 4),
                    'trees': brief(column(held, 'predicted_quality'), y_h),
                    'robust_quality_mapped': brief(calibrated(p_h, *POINTS_JAW_CALIBRATION),
                                                   y_h)},
        'recomputation_check_on_fit_rows': {
            'csv': args.fit, 'grasps': len(fit),
            'auc_logged_p': round(roc_auc(column(fit, 'predicted_quality'), y_f), 4),
            'auc_recomputed_p': round(roc_auc(recomputed(fit), y_f), 4),
            'correlation': round(float(np.corrcoef(column(fit, 'predicted_quality'),
                                                   recomputed(fit))[0, 1]), 4)}}
    with open(args.out, 'w') as f:
        f.write(json.dumps(out, indent=1) + '\n')
    print(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
