"""make demo's totals: the clutter-removal metrics from its per-heap rows, computed by
push_experiment.clutter_metrics (the study's functions), and the line it prints."""

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'scripts'))

import demo  # noqa: E402, I100


def heap_row(objects, picks, grasp_failures, pushes, actions, seconds):
    return {'objects': objects, 'picks': picks, 'grasp_failures': grasp_failures,
            'pushes': pushes, 'actions': actions, 'failures': actions - picks - pushes,
            'pushes_without_motion': 0, 'pushes_without_contact': 0, 'seconds': seconds}


def test_demo_prints_the_clutter_removal_metrics_of_its_heaps():
    rows = [heap_row(3, 3, 1, 0, 4, 60.0), heap_row(2, 1, 1, 1, 3, 30.0)]
    t = demo.totals_of(rows)
    assert (t['heaps'], t['heaps_cleared'], t['picks'], t['objects']) == (2, 1, 4, 5)
    assert t['clutter_removal'] == pytest.approx({
        'grasp_success_rate': 0.6667, 'declutter_rate': 0.8, 'completion_rate': 0.5,
        'action_efficiency': 0.5714, 'picks_per_hour': 160.0, 'grasps': 6, 'pushes': 1})
    line = demo.totals_line(t)
    for words in ('grasp success 0.667 (4 of 6 grasps)', 'declutter 0.800',
                  'completion 0.500 (1 of 2 heaps cleared)', 'action efficiency 0.571',
                  '160 picks per hour of wall time'):
        assert words in line
