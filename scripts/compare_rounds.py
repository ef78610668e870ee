"""Two clutter-removal runs of the same rounds (same scene, seed and round ids), one mode:
the clutter-removal rates of each and their paired difference (after - before), the
study's own bootstrap over rounds (``push_experiment.clutter_metrics``;
docs/results/grasp_calibration_points11, the selection step).

    python scripts/compare_rounds.py BEFORE_DIR AFTER_DIR --scene pile_5 --mode grasp_only \
        --out FILE
"""

import argparse
import csv
import json
import pathlib

from push_experiment.clutter_metrics import mode_metrics, paired_rates
from push_experiment.cycle_summary import (bootstrap_indices, BOOTSTRAP_SEED,
                                           paired_records, RESAMPLES)


def _rounds(folder: str, scene: str, mode: str, arm: str) -> list:
    """``folder``'s rounds of ``scene`` and ``mode``, relabelled as mode ``arm``."""
    with open(pathlib.Path(folder) / 'rounds.csv', newline='') as f:
        return [dict(r, mode=arm) for r in csv.DictReader(f)
                if r['scene'] == scene and r['mode'] == mode]


def compare(before: str, after: str, scene: str, mode: str) -> dict:
    records = _rounds(before, scene, mode, 'before') + _rounds(after, scene, mode, 'after')
    ids, rows = paired_records(records, ['before', 'after'], 'round_id')
    if not ids:
        raise ValueError(f'no common {scene} {mode} rounds in {before} and {after}')
    if [r['objects'] for r in rows['before']] != [r['objects'] for r in rows['after']]:
        raise ValueError('the runs differ in objects per round: not the same rounds')
    index = bootstrap_indices(len(ids), RESAMPLES, BOOTSTRAP_SEED)
    return {'scene': scene, 'mode': mode, 'rounds': len(ids),
            'before': mode_metrics(rows['before']), 'after': mode_metrics(rows['after']),
            'paired': paired_rates(rows['after'], rows['before'], index),
            'bootstrap': {'seed': BOOTSTRAP_SEED, 'resamples': RESAMPLES,
                          'paired_by': 'round_id'}}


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
