"""Executed suction grasps of a grasp-calibration CSV by approach tilt: per band the
grasps, success, mean predicted quality and AUC, and the AUC within and across bands.

    python scripts/tilt_bins.py CSV --out FILE [--edges 0 5 10 15 20]

A change that adds tilted candidates changes which grasps are executed; this tells a
model that ranks tilted cups worse (lower AUC within the tilted band) from a population
that is harder to rank (docs/results/grasp_calibration_points10, the diagnosis).
"""

import argparse
import csv
import json
import pathlib

from grasp_quality.calibration import roc_auc
import numpy as np


def bands(path: str, edges, gripper: str = 'suction') -> dict:
    with open(path, newline='') as f:
        rows = [r for r in csv.DictReader(f)
                if r['source'] == 'observed' and r['gripper'] == gripper]
    tilt = np.array([float(r['approach_tilt']) for r in rows])
    y = np.array([int(r['outcome']) for r in rows])
    q = np.array([float(r['predicted_quality']) for r in rows])
    out = {'csv': pathlib.Path(path).name, 'gripper': gripper, 'grasps': len(rows),
           'auc': _auc(q, y), 'bands': []}
    # The last band is closed: a tilt clipped onto the cone's edge belongs to it.
    hi_edge = np.nextafter(edges[-1], np.inf)
    for lo, hi in zip(edges[:-1], list(edges[1:-1]) + [hi_edge]):
        m = (tilt >= lo) & (tilt < hi)
        out['bands'].append({'tilt_deg': [lo, float(min(hi, edges[-1]))], 'grasps': int(m.sum()),
                             'success': _mean(y[m]), 'predicted': _mean(q[m]),
                             'auc': _auc(q[m], y[m])})
    return out


def _mean(v) -> float | None:
    return round(float(np.mean(v)), 4) if len(v) else None


def _auc(q, y) -> float | None:
    a = roc_auc(q, y) if len(y) and 0 < y.sum() < len(y) else None
    return None if a is None else round(float(a), 4)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('csv')
    parser.add_argument('--edges', type=float, nargs='+', default=[0.0, 5.0, 10.0, 15.0, 20.0])
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    result = bands(args.csv, args.edges)
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1) + '\n')
    print(json.dumps(result, indent=1))


if __name__ == '__main__':
    main()
