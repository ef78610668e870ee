"""Grasping alone with hindsight: the oracle's pick passes over what the arm refuses, the
summary follows from the rows, argument errors, and one tiny round in pybullet (its
first state is grasp_oracle's start state, row for row)."""

import csv
import json

import numpy as np
from push_experiment import grasp_hindsight as gh
from push_experiment import grasp_oracle as go
import pytest


class Arm:
    """A cell whose YuMi model refuses the grasps at the given x positions."""

    def __init__(self, refused_x):
        self.refused_x, self.asked = set(refused_x), []

    def plan_grasp(self, kind, position, rotation, width, place_pose=None):
        from yumi_motion.grasp_motion import GraspRefused
        self.asked.append(float(position[0]))
        if float(position[0]) in self.refused_x:
            raise GraspRefused('outside the workspace')
        return 'plan'


def _cands():
    n = 3
    positions = np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)])
    ones = np.ones(n, dtype=bool)
    q = np.array([0.9, 0.8, 0.7])
    return [go.ObjectCandidates(4, 'suction', positions, np.tile(np.eye(3), (n, 1, 1)),
                                np.zeros(n), q, q, ones, ones, ones)]


def _row(candidate, success, free=1, predicted=0.5):
    return {'cluster': 4, 'gripper': 'suction', 'candidate': candidate, 'success': success,
            'model_free': free, 'predicted_quality': predicted}


def test_the_pick_is_the_oracles_order_among_successes_the_arm_plans():
    rows = [_row(0, 1, free=0, predicted=0.9), _row(1, 1, predicted=0.6),
            _row(2, 1, predicted=0.8), _row(1, 0, predicted=0.99)]
    # Collision-free first, then predicted quality: row 2 (x = 2), then row 1, then row 0.
    arm = Arm(refused_x=[])
    assert gh.hindsight_pick(arm, _cands(), rows) == (2, 0)
    arm = Arm(refused_x=[2.0])
    assert gh.hindsight_pick(arm, _cands(), rows) == (1, 1)
    assert arm.asked == [2.0, 1.0]
    assert gh.hindsight_pick(Arm(refused_x=[0.0, 1.0, 2.0]), _cands(), rows) == (None, 3)
    assert gh.hindsight_pick(Arm([]), _cands(), [_row(0, 0)]) == (None, 0)


def test_summary_numbers_follow_from_the_rows():
    rounds = [{'round_id': '0', 'objects': '5', 'picks': '5', 'end': 'bin clear',
               'arm_refused': '1', 'ejected': '0', 'error': ''},
              {'round_id': '1', 'objects': '5', 'picks': '3', 'end': 'stuck',
               'arm_refused': '0', 'ejected': '1', 'error': ''},
              {'round_id': '2', 'objects': '5', 'picks': '0', 'end': '',
               'arm_refused': '0', 'ejected': '0', 'error': 'ValueError: x'}]
    states = [{'round_id': '0', 'executed': '10', 'oracle_repeats': '3',
               'oracle_repeat_successes': '2', 'error': ''},
              {'round_id': '1', 'executed': '7', 'oracle_repeats': '3',
               'oracle_repeat_successes': '3', 'error': ''},
              {'round_id': '2', 'executed': '9', 'oracle_repeats': '3',
               'oracle_repeat_successes': '0', 'error': ''}]
    s = gh.summarize(rounds, states, [])
    assert (s['rounds'], s['rounds_with_error'], s['objects'], s['picks']) == (2, 1, 10, 8)
    assert (s['declutter'], s['completion']) == (0.8, 0.5)
    assert s['ends'] == {'bin clear': 1, 'stuck': 1}
    assert s['objects_left'] == {'0': 1, '2': 1}
    assert (s['ejected'], s['arm_refused_successes']) == (1, 1)
    assert (s['states'], s['candidates_executed']) == (2, 17)
    assert s['oracle_repeat'] == {'executions': 6, 'successes': 5, 'success_rate': 0.8333}


@pytest.mark.parametrize('argv, message', [
    (['--seed', '26'], 'other than 26'),
    (['--rounds', '0'], '--rounds >= 1'),
    (['--top', '0'], '--top >= 1'),
    (['--scene', 'heap_5'], 'pile'),
])
def test_bad_arguments_are_refused_by_name(argv, message, tmp_path, capsys):
    assert gh.main(argv + ['--out', str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow_physics
def test_a_round_is_followed_to_its_end_and_starts_as_the_oracles_start(tmp_path):
    common = ['--scene', 'pile_2', '--rounds', '1', '--seed', '5', '--top', '1',
              '--random', '1', '--oracle-repeats', '1']
    assert gh.main(common + ['--out', str(tmp_path / 'h')]) == 0
    assert go.main(common + ['--states', 'start', '--out', str(tmp_path / 'o')]) == 0

    def rows(path):
        with open(path, newline='') as f:
            return list(csv.DictReader(f))
    (record,) = rows(tmp_path / 'h' / 'rounds.csv')
    states = rows(tmp_path / 'h' / 'states.csv')
    assert record['error'] == '' and record['end'] in ('bin clear', 'stuck')
    assert len(states) == int(record['steps']) >= 1
    assert [s['stage'] for s in states] == [f'step_{k}' for k in range(len(states))]
    assert int(record['picks']) == len(states) - (record['end'] == 'stuck')
    assert (record['end'] == 'bin clear') == (int(record['picks']) == 2)

    def strip(r):
        return {k: v for k, v in r.items() if k not in ('state', 'stage')}
    first = [strip(r) for r in rows(tmp_path / 'h' / 'candidates.csv')
             if r['stage'] == 'step_0']
    assert first and first == [strip(r) for r in rows(tmp_path / 'o' / 'candidates.csv')]
    summary = json.loads((tmp_path / 'h' / 'summary.json').read_text())
    assert summary == gh.summarize([record], states, [])
    assert summary['picks'] == int(record['picks'])
