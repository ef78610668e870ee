"""Two grasp-calibration fit CSVs of the same heaps, before and after a model change:
per observed gripper the grasps executed, their successes, the raw quality's AUC and the
failure kinds (issue 24; the selection step of a PLAN.md).

    python scripts/compare_fit_rows.py BEFORE.csv AFTER.csv --out FILE
"""

import argparse
import csv
import json
import pathlib

from grasp_quality.calibration import roc_auc
import numpy as np


def summary(path: str) -> dict:
    with open(path, newline='') as f:
        rows = [r for r in csv.DictReader(f) if r['source'] == 'observed']
    out = {'csv': pathlib.Path(path).name,
           'heaps': len({r['heap_id'] for r in rows})}
    for gripper in ('parallel_jaw', 'suction'):
        mine = [r for r in rows if r['gripper'] == gripper]
        y = np.array([int(r['outcome']) for r in mine])
        q = np.array([float(r['predicted_quality']) for r in mine])
        failures = {}
        for r in mine:
            if r['failure']:
                failures[r['failure']] = failures.get(r['failure'], 0) + 1
        out[gripper] = {'grasps': len(mine), 'successes': int(y.sum()),
                        'auc_raw': round(roc_auc(q, y), 4) if len(mine) else None,
                        'failures': dict(sorted(failures.items()))}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('before')
    parser.add_argument('after')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    result = {'before': summary(args.before), 'after': summary(args.after)}
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + '\n')
    for gripper in ('parallel_jaw', 'suction'):
        b, a = result['before'][gripper], result['after'][gripper]
        print(f"{gripper}: grasps {b['grasps']} -> {a['grasps']}, successes "
              f"{b['successes']} -> {a['successes']}, AUC {b['auc_raw']} -> {a['auc_raw']}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
