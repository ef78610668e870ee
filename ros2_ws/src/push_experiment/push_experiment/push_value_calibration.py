"""Calibration of the value rule's Psi_p against executed pushes (issue 26, item 5).

    python -m push_experiment.push_value_calibration fit \
        --pushes docs/results/clutter_removal/push_calibration/pushes.csv \
        --out docs/results/clutter_removal/push_calibration/calibration.json
    python -m push_experiment.push_value_calibration check --pushes DIR/pushes.csv \
        --out DIR/calibration.json

``pushes.csv`` (:mod:`push_experiment.clutter_removal`) holds every executed push of a
value mode: ``predicted`` (the planner's predicted Q_o* after it, the raw Psi_p) and
``picked_next`` (whether the next action picked). ``fit`` fits the monotone map from
the one to the other as the grasp maps are fitted
(:func:`grasp_quality.calibration.isotonic_map`, blocks of >= ``min_block`` pushes);
``check`` applies the cycle's default map (``push_cell.params.CycleParams``) to other
pushes. Both write the reliability bins, ECE, Brier and AUC of the raw and the
calibrated Psi_p (:func:`grasp_quality.calibration.calibration_summary`).
"""

import argparse
import csv
import json
import os

from grasp_quality.calibration import calibrated, calibration_summary, isotonic_map
import numpy as np
from numpy.typing import NDArray

#: Blocks of at least this many pushes per knot (the grasp maps' setting, issue 24).
MIN_BLOCK = 10


def read_pushes(path: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(n,) raw predictions and (n,) outcomes (1: the next action picked) of a pushes.csv.

    Raises
    ------
    ValueError
        The file has no push.
    """
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f'expected at least one push in {path}, got none')
    predicted = np.array([float(r['predicted']) for r in rows], dtype=np.float64)
    picked = np.array([float(r['picked_next']) for r in rows], dtype=np.float64)
    return predicted, picked


def summaries(predicted, picked, knots: tuple) -> dict:
    """``raw`` and ``calibrated`` calibration summaries of pushes under ``knots``."""
    return {'raw': calibration_summary(predicted, picked),
            'calibrated': calibration_summary(calibrated(predicted, *knots), picked)}


def fit(predicted, picked, min_block: int = MIN_BLOCK) -> dict:
    """The isotonic map of ``predicted`` to ``picked`` and its in-sample summaries."""
    knots = isotonic_map(predicted, picked, min_block)
    return {'n': int(len(predicted)), 'min_block': int(min_block),
            'map': {'predicted': list(knots[0]), 'picked': list(knots[1])},
            **summaries(predicted, picked, knots)}


def check(predicted, picked, knots: tuple | None = None) -> dict:
    """``knots`` (default the cycle's, ``CycleParams().push_calibration``) on other
    predictions."""
    if knots is None:
        from push_cell.params import CycleParams
        knots = CycleParams().push_calibration
    return {'n': int(len(predicted)),
            'map': {'predicted': list(knots[0]), 'picked': list(knots[1])},
            **summaries(predicted, picked, knots)}


def write_result(path: str, result: dict) -> None:
    """``result`` as indented JSON with a final newline."""
    with open(path, 'w') as f:
        json.dump(result, f, indent=1)
        f.write('\n')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('command', choices=('fit', 'check'))
    parser.add_argument('--pushes', required=True, help='a pushes.csv of clutter_removal')
    parser.add_argument('--out', required=True, help='the calibration.json to write')
    parser.add_argument('--min-block', type=int, default=MIN_BLOCK)
    args = parser.parse_args(argv)
    predicted, picked = read_pushes(args.pushes)
    result = fit(predicted, picked, args.min_block) if args.command == 'fit' \
        else check(predicted, picked)
    write_result(args.out, {'command': args.command, 'pushes': os.path.relpath(args.pushes),
                            **result})
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
