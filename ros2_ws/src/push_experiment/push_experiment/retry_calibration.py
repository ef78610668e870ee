"""Calibration of grasps on an object that already missed (issue 24, the retry rule).

    python -m push_experiment.retry_calibration fit \
        --grasps docs/results/clutter_removal/retry_calibration/grasps.csv \
        --out docs/results/clutter_removal/retry_calibration/calibration.json
    python -m push_experiment.retry_calibration check --grasps DIR/grasps.csv \
        [--map FIT.json] --out DIR/calibration.json
    python -m push_experiment.retry_calibration compare --with-map DIR --without-map DIR2 \
        --out compare.json

``grasps.csv`` (:mod:`push_experiment.clutter_removal`) logs every executed grasp in
order with ``target``, the object the gripper closed or sealed on (the sim's id, misses
too). A grasp is a *retry* when its target missed earlier in the same round and mode.
``fit`` fits the monotone map from a retry's predicted quality to whether it picked
(:func:`push_experiment.push_value_calibration.fit`: isotonic, blocks of >= ``min_block``);
``check`` applies the cycle's default (``push_cell.params.CycleParams.retry_calibration``)
or ``--map``'s to other retries. Both write the reliability bins, ECE, Brier and AUC of
the raw and the mapped quality, and how well the cycle's own memory (``retried``: it held
the grasp's object as missed before, :class:`push_cell.step.MissedGrasps`) found the
retries.
``compare`` pairs two clutter_removal runs of the same rounds, one with the map and one
``--no-retry-map``: per scene and mode, each run's rates and the paired difference (with
minus without; :func:`push_experiment.clutter_metrics.scene_summary`'s bootstrap).
"""

import argparse
import csv
import json
import os

import numpy as np
from push_experiment.push_value_calibration import check, fit, MIN_BLOCK, write_result


def retries(rows: list) -> tuple[list, list]:
    """(retry rows, the other rows) of grasps.csv rows (any order; rounds are told apart
    by file, scene, round and mode)."""
    rounds = {}
    for row in rows:
        key = (row.get('file', ''), row['scene'], row['round_id'], row['mode'])
        rounds.setdefault(key, []).append(row)
    again, first = [], []
    for grasps in rounds.values():
        missed = set()
        for row in sorted(grasps, key=lambda r: int(r['grasp'])):
            target = row.get('target', '')
            (again if target != '' and target in missed else first).append(row)
            if row['success'] != 'True' and target != '':
                missed.add(target)
    return again, first


def read_grasps(path: str) -> list:
    """Rows of a grasps.csv that logs targets.

    Raises
    ------
    ValueError
        No grasp, or no ``target`` column (a log written before it was kept).
    """
    with open(path, newline='') as f:
        rows = [{**row, 'file': path} for row in csv.DictReader(f)]
    if not rows:
        raise ValueError(f'expected at least one grasp in {path}, got none')
    if 'target' not in rows[0]:
        raise ValueError(f'expected a target column in {path} (the object each grasp '
                         'closed or sealed on), got none')
    return rows


def arrays(rows: list) -> tuple:
    """(n,) predicted qualities and (n,) outcomes (1: picked) of grasp rows."""
    predicted = np.array([float(r['predicted_quality']) for r in rows], dtype=np.float64)
    picked = np.array([float(r['success'] == 'True') for r in rows], dtype=np.float64)
    return predicted, picked


def memory(again: list, first: list) -> dict:
    """How the cycle's ``retried`` flag matched the retries (None without the column)."""
    if not again and not first or 'retried' not in (again or first)[0]:
        return None
    flagged_again = sum(r['retried'] == 'True' for r in again)
    flagged_first = sum(r['retried'] == 'True' for r in first)
    flagged = flagged_again + flagged_first
    return {'retries': len(again), 'flagged': flagged, 'flagged_retries': flagged_again,
            'precision': flagged_again / flagged if flagged else None,
            'recall': flagged_again / len(again) if again else None}


def read_map(path: str) -> tuple:
    """(knots_x, knots_y) of the ``map`` of a ``fit`` or ``check`` json.

    Raises
    ------
    ValueError
        The file cannot be read, has no ``map``, or its knots are not a monotone map.
    """
    from grasp_quality.calibration import check_calibration_map
    try:
        with open(path) as f:
            knots = json.load(f)['map']
        x, y = tuple(knots['predicted']), tuple(knots['picked'])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f'expected a retry map json with map.predicted / map.picked in '
                         f'{path}, got {type(err).__name__}: {err}') from None
    check_calibration_map(x, y)
    return tuple(float(v) for v in x), tuple(float(v) for v in y)


def report(rows: list, command: str, min_block: int = MIN_BLOCK,
           knots: tuple | None = None) -> dict:
    """``fit`` or ``check`` (of ``knots``, default the cycle's map) on the retries of
    ``rows``, with the first tries for reference."""
    again, first = retries(rows)
    if not again:
        raise ValueError('expected at least one retry (a grasp on an object that missed '
                         'earlier in its round), got none')
    predicted, picked = arrays(again)
    if command == 'fit':
        result = fit(predicted, picked, min_block)
    else:
        if knots is None:
            from push_cell.params import CycleParams
            knots = CycleParams().retry_calibration
        result = check(predicted, picked, knots)
    fp, fo = arrays(first) if first else (np.zeros(0), np.zeros(0))
    result['first_tries'] = {'n': len(first),
                             'mean_predicted': float(fp.mean()) if len(first) else None,
                             'success_rate': float(fo.mean()) if len(first) else None}
    result['retries'] = {'mean_predicted': float(predicted.mean()),
                         'success_rate': float(picked.mean())}
    result['memory'] = memory(again, first)
    return result


#: How ``compare`` names the run without the map (the pairs' reference).
WITHOUT = ' without retry map'


def compare(with_rows: list, without_rows: list) -> dict:
    """``{scene: {mode: scene_summary}}`` of the rounds both runs have (rounds.csv rows)."""
    from push_experiment.clutter_metrics import scene_summary
    out = {}
    for scene in dict.fromkeys(r['scene'] for r in with_rows):
        out[scene] = {}
        for mode in dict.fromkeys(r['mode'] for r in with_rows if r['scene'] == scene):
            rows = [r for r in with_rows if (r['scene'], r['mode']) == (scene, mode)]
            rows += [{**r, 'mode': mode + WITHOUT} for r in without_rows
                     if (r['scene'], r['mode']) == (scene, mode)]
            out[scene][mode] = scene_summary(rows, [mode + WITHOUT, mode], mode + WITHOUT)
    return out


def _rounds(folder: str) -> list:
    with open(os.path.join(folder, 'rounds.csv'), newline='') as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f'expected rounds in {folder}/rounds.csv, got none')
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('command', choices=('fit', 'check', 'compare'))
    parser.add_argument('--grasps', nargs='+', default=[],
                        help='fit, check: grasps.csv files of clutter_removal (with targets)')
    parser.add_argument('--with-map', help='compare: a clutter_removal --out folder')
    parser.add_argument('--without-map', help='compare: the same rounds, --no-retry-map')
    parser.add_argument('--out', required=True, help='the json to write')
    parser.add_argument('--map', default=None,
                        help="check: the map of this fit json instead of the cycle's")
    parser.add_argument('--min-block', type=int, default=MIN_BLOCK)
    args = parser.parse_args(argv)
    try:
        if args.command == 'compare':
            if not (args.with_map and args.without_map):
                raise ValueError('expected --with-map and --without-map, got '
                                 f'{args.with_map!r}, {args.without_map!r}')
            result = {'command': 'compare', 'with_map': os.path.relpath(args.with_map),
                      'without_map': os.path.relpath(args.without_map),
                      'scenes': compare(_rounds(args.with_map), _rounds(args.without_map))}
        else:
            if not args.grasps:
                raise ValueError('expected --grasps, got none')
            rows = [row for path in args.grasps for row in read_grasps(path)]
            result = {'command': args.command,
                      'grasps': [os.path.relpath(p) for p in args.grasps],
                      **report(rows, args.command, args.min_block,
                               read_map(args.map) if args.map else None)}
    except ValueError as err:
        print(f'retry_calibration: error: {err}')
        return 2
    write_result(args.out, result)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
