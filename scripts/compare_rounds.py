"""Two clutter-removal runs of the same rounds (same scene, seed and round ids), one mode:
declutter and grasp success of each and their paired difference (after - before), a
bootstrap over rounds (docs/results/grasp_calibration_points11, the selection step).

    python scripts/compare_rounds.py BEFORE_DIR AFTER_DIR --scene pile_5 --mode grasp_only \
        --out FILE
"""

import argparse
import csv
import json
import pathlib

import numpy as np

RESAMPLES = 10_000
SEED = 12


def _rounds(folder: str, scene: str, mode: str) -> dict:
    with open(pathlib.Path(folder) / 'rounds.csv', newline='') as f:
        return {int(r['round_id']): r for r in csv.DictReader(f)
                if r['scene'] == scene and r['mode'] == mode and not r.get('error')}


def _rates(rows) -> tuple:
    """(declutter, grasp success) pooled over ``rows``' objects and grasps, as arrays of
    per-round counts: picks, objects, grasps."""
    picks = np.array([int(r['picks']) for r in rows], dtype=np.float64)
    objects = np.array([int(r['objects']) for r in rows], dtype=np.float64)
    grasps = np.array([int(r['grasps']) for r in rows], dtype=np.float64)
    return picks, objects, grasps


def compare(before: str, after: str, scene: str, mode: str) -> dict:
    a, b = _rounds(before, scene, mode), _rounds(after, scene, mode)
    ids = sorted(set(a) & set(b))
    if not ids:
        raise ValueError(f'no common {scene} {mode} rounds in {before} and {after}')
    pa, oa, ga = _rates([a[i] for i in ids])
    pb, ob, gb = _rates([b[i] for i in ids])
    if not np.array_equal(oa, ob):
        raise ValueError('the runs differ in objects per round: not the same rounds')
    out = {'scene': scene, 'mode': mode, 'rounds': len(ids),
           'before': {'declutter_rate': pa.sum() / oa.sum(),
                      'grasp_success_rate': pa.sum() / max(ga.sum(), 1.0),
                      'picks': int(pa.sum()), 'grasps': int(ga.sum())},
           'after': {'declutter_rate': pb.sum() / ob.sum(),
                     'grasp_success_rate': pb.sum() / max(gb.sum(), 1.0),
                     'picks': int(pb.sum()), 'grasps': int(gb.sum())}}
    rng = np.random.default_rng(SEED)
    idx = rng.integers(0, len(ids), size=(RESAMPLES, len(ids)))
    sums = lambda v: v[idx].sum(axis=1)   # noqa: E731
    dec = sums(pb) / sums(ob) - sums(pa) / sums(oa)
    suc = sums(pb) / np.maximum(sums(gb), 1.0) - sums(pa) / np.maximum(sums(ga), 1.0)
    out['paired'] = {
        'declutter_rate': {'mean': out['after']['declutter_rate']
                           - out['before']['declutter_rate'],
                           'ci95': np.percentile(dec, [2.5, 97.5]).tolist()},
        'grasp_success_rate': {'mean': out['after']['grasp_success_rate']
                               - out['before']['grasp_success_rate'],
                               'ci95': np.percentile(suc, [2.5, 97.5]).tolist()}}
    out['bootstrap'] = {'seed': SEED, 'resamples': RESAMPLES, 'paired_by': 'round_id'}
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('before')
    parser.add_argument('after')
    parser.add_argument('--scene', default='pile_5')
    parser.add_argument('--mode', default='grasp_only')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    result = compare(args.before, args.after, args.scene, args.mode)
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(args.out).write_text(json.dumps(result, indent=1) + '\n')
    print(json.dumps(result, indent=1))


if __name__ == '__main__':
    main()
