"""Grasp oracle: candidate selection, the listing checked against the evaluation, the
summary's numbers from hand-made rows, argument errors, and one tiny run in pybullet
(a rebuilt state gives the same outcome twice; the summary follows from the rows)."""

import json
from types import SimpleNamespace

import numpy as np
from push_experiment import grasp_oracle as go
import pytest


def group(predicted, free=None, nominal=None, within=None, kind='suction', oid=0):
    n = len(predicted)
    positions = np.arange(3 * n, dtype=float).reshape(n, 3)
    frames = np.tile(np.eye(3), (n, 1, 1))
    ones = np.ones(n, dtype=bool)
    return go.ObjectCandidates(oid, kind, positions, frames, np.zeros(n),
                               np.asarray(predicted, dtype=float),
                               np.asarray(predicted, dtype=float),
                               ones if free is None else np.asarray(free, dtype=bool),
                               ones if nominal is None else np.asarray(nominal, dtype=bool),
                               ones if within is None else np.asarray(within, dtype=bool))


def test_model_order_is_quality_then_free_then_nominal_then_sample_order():
    c = group([0.0, 0.5, 0.0, 0.0, 0.9, 0.0], free=[1, 1, 0, 1, 1, 1],
              nominal=[0, 1, 1, 1, 1, 0])
    # 4 (0.9), 1 (0.5), then the zeros: free and nominal 3, free 0 and 5, colliding 2
    assert go.model_order(c).tolist() == [4, 1, 3, 0, 5, 2]


def test_select_takes_the_top_then_a_seeded_random_of_the_rest_within_the_limits():
    c = group([0.8, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0, 0.0],
              within=[1, 1, 1, 0, 1, 1, 1, 1])
    chosen = go.select(c, 2, 3, np.random.default_rng(5))
    assert chosen[:2] == [(0, 'top', 1.0), (2, 'top', 1.0)]
    rest = [i for i, how, _ in chosen[2:]]
    assert len(rest) == 3 and len(set(rest)) == 3
    assert set(rest) <= {1, 4, 5, 6, 7} and 3 not in rest        # 3 is outside the limits
    assert all(how == 'random' and w == pytest.approx(5 / 3) for _, how, w in chosen[2:])
    assert go.select(c, 2, 3, np.random.default_rng(5)) == chosen  # seeded
    everything = go.select(c, 2, 10, np.random.default_rng(5))
    assert len(everything) == 7 and everything[-1][2] == 1.0       # all of the rest


def test_reported_grasps_are_found_among_the_candidates_or_refused():
    c = group([0.0, 0.7, 0.2], oid=3)
    grasp = SimpleNamespace(object_id=3, kind='suction', position=c.positions[1],
                            rotation=c.frames[1], quality=0.7)
    assert go.match_reported([c], [grasp]) == {(3, 'suction', 1): 0}
    with pytest.raises(ValueError, match='reported grasp 0'):
        go.match_reported([c], [SimpleNamespace(**{**vars(grasp), 'quality': 0.5})])
    with pytest.raises(ValueError, match='no match'):
        go.match_reported([c], [SimpleNamespace(**{**vars(grasp), 'kind': 'parallel_jaw'})])


def test_auc_known_answers():
    assert go._auc(np.array([0.1, 0.2, 0.3, 0.4]), np.array([0, 0, 1, 1], bool)) == 1.0
    assert go._auc(np.array([0.4, 0.3, 0.2, 0.1]), np.array([0, 0, 1, 1], bool)) == 0.0
    assert go._auc(np.zeros(4), np.array([0, 1, 0, 1], bool)) == 0.5      # ties: one half
    assert go._auc(np.ones(3), np.ones(3, bool)) is None


def cand(state, gripper, q, success, top1=0, free=1, rank=-1, weight=1.0, obj=0,
         shape='box:50'):
    return {'state': state, 'gripper': gripper, 'predicted_quality': q, 'success': success,
            'top1': top1, 'model_free': free, 'model_rank': rank, 'weight': weight,
            'true_object': obj, 'picked_object': obj if success else -1, 'shape': shape,
            'failure': '' if success else 'no_seal'}


STATES = [
    {'state': '0:start', 'stage': 'start', 'shapes': '0=box:50;1=urdf:007',
     'top1_quality': 0.9, 'repeat_same': 1, 'oracle_repeats': 3,
     'oracle_repeat_successes': 2, 'first_picked': 0, 'error': ''},
    {'state': '0:after_first', 'stage': 'after_first', 'shapes': '0=box:50;1=urdf:007',
     'top1_quality': 0.0, 'repeat_same': 1, 'oracle_repeats': 0,
     'oracle_repeat_successes': 0, 'first_picked': '', 'error': ''},
    {'state': '1:start', 'stage': 'start', 'error': 'boom'},     # left out everywhere
]
ROWS = [
    # state 0: the model's top-1 (suction 0.9) fails, a jaw grasp at 0 takes object 0
    cand('0:start', 'suction', 0.9, 0, top1=1, rank=0),
    cand('0:start', 'suction', 0.4, 0, rank=1, obj=1, shape='urdf:007'),
    cand('0:start', 'parallel_jaw', 0.0, 1, free=0, weight=4.0),
    # state 1: top-1 at quality 0 succeeds on object 0; object 1 has no candidate
    cand('0:after_first', 'parallel_jaw', 0.0, 1, top1=1, rank=0),
    cand('0:after_first', 'suction', 0.05, 0, rank=1),
    cand('1:start', 'suction', 0.9, 1, top1=1, rank=0),
]


def test_summary_numbers_follow_from_the_rows():
    s = go.summarize(STATES, ROWS)
    assert s['states'] == 2 and s['states_with_error'] == 1 and s['candidates_executed'] == 5
    a = s['all']
    assert a['ceiling'] == 1.0 and a['oracle_reported'] == 0.5
    assert a['oracle_model_free'] == 0.5          # state 0's success: model says collides
    assert a['model_top1'] == 0.5 and a['model_top1_states'] == 2
    assert a['top1_quality_above_0'] == 0.0 and a['top1_quality_above_0_states'] == 1
    # state 0: success 0.0 below failures 0.9, 0.4 -> AUC 0; state 1: success 0.0 below
    # failure 0.05 -> 0
    assert a['auc_within_state'] == 0.0 and a['auc_states'] == 2
    assert s['by_stage']['start']['states'] == 1 and s['by_stage']['start']['ceiling'] == 1.0
    jaw, cup = s['by_gripper']['parallel_jaw'], s['by_gripper']['suction']
    assert jaw['candidates'] == 2 and jaw['success_rate'] == 1.0 and jaw['ceiling'] == 1.0
    assert jaw['model_collides_success_rate'] == 1.0 and jaw['model_top1'] == 1.0
    assert cup['success_rate'] == 0.0 and cup['failures'] == {'no_seal': 3}
    assert cup['model_top1'] == 0.0
    bins = {b['bin']: b for b in s['quality_bins']}
    assert bins['0']['n'] == 2 and bins['0']['successes'] == 2
    assert bins['(0.0, 0.1]']['n'] == 1 and bins['(0.3, 0.4]']['n'] == 1
    assert bins['(0.8, 0.9]'] == {'bin': '(0.8, 0.9]', 'n': 1, 'successes': 0,
                                  'success_rate': 0.0, 'weighted_rate': 0.0}
    assert sum(b['n'] for b in s['quality_bins']) == 5
    jaw_zero = {b['bin']: b for b in jaw['quality_bins']}['0']
    assert jaw_zero['weighted_rate'] == 1.0
    assert s['top1_quality_0_states'] == 1
    assert s['restore_check'] == {'states': 2, 'same_outcome': 2}
    assert s['oracle_repeat'] == {'executions': 3, 'successes': 2, 'success_rate': 0.6667,
                                  'states': 1}
    assert s['cycle_first_grasp'] == {'states': 1, 'picked': 0, 'success_rate': 0.0}
    o = s['objects']
    assert o['objects'] == 4 and o['untaken'] == 2 and o['untaken_rate'] == 0.5
    assert o['untaken_without_candidates'] == 1          # object 1 of state 1
    assert o['untaken_by_kind'] == {'urdf': 2} and o['shapes_never_taken'] == ['urdf:007']


def test_weighted_rate_weighs_the_random_rows():
    rows = [cand('0:start', 'suction', 0.0, 1, weight=1.0),
            cand('0:start', 'suction', 0.0, 0, weight=3.0)]
    b = go.quality_bins(rows)[0]
    assert b['success_rate'] == 0.5 and b['weighted_rate'] == 0.25


@pytest.mark.parametrize('argv, message', [
    (['--seed', '26'], 'other than 26'),
    (['--states', 'after_first'], "with 'start'"),
    (['--states', 'start', 'later'], '--states'),
    (['--top', '0'], '--top >= 1'),
    (['--random', '-1'], '--random >= 0'),
    (['--scene', 'heap_5'], 'pile'),
])
def test_bad_arguments_are_refused_by_name(argv, message, tmp_path, capsys):
    assert go.main(argv + ['--out', str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow_physics
def test_a_rebuilt_state_gives_the_same_outcome_twice_and_the_summary_follows(tmp_path):
    from push_experiment import clutter_scenes
    from push_experiment.clutter_removal import round_seed
    from push_experiment.config import StudyConfig
    from push_experiment.runner import _process_world
    import pybullet
    argv = ['--scene', 'pile_2', '--rounds', '1', '--seed', '5', '--states', 'start',
            'after_first', '--top', '1', '--random', '1', '--oracle-repeats', '1',
            '--out', str(tmp_path)]
    assert go.main(argv) == 0
    states = go.read_csv(str(tmp_path / 'states.csv'))
    rows = go.read_csv(str(tmp_path / 'candidates.csv'))
    assert states and not any(s['error'] for s in states)
    assert states[0]['stage'] == 'start' and states[0]['repeat_same'] == '1'
    assert sum(r['top1'] for r in rows if r['state'] == states[0]['state']) == 1
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary == json.loads(json.dumps(go.summarize(states, rows)))
    assert summary['candidates_executed'] == len(rows) == sum(s['executed'] for s in states)
    config = json.loads((tmp_path / 'config.json').read_text())
    assert config['complete'] is True and config['seeds']['master'] == 5
    # Execute one candidate twice from the rebuilt scene, by hand: the same outcome, and
    # another execution seed is a different draw of the error.
    cell = _process_world(StudyConfig()).cell
    scene = clutter_scenes.generate_round(cell, 'pile_2', 0, round_seed(5, 'pile_2', 0),
                                          'pile', 2)
    clutter_scenes.load_round(cell, scene)
    low, high = pybullet.getAABB(cell.bodies[0], physicsClientId=cell.client)
    pose = np.r_[0.5 * (np.add(low, high))[:2], high[2]]     # on top of object 0
    turn = np.diag([1.0, -1.0, -1.0])                         # straight down
    one, two = (go._execute(cell, scene, 'suction', pose, turn, 0.0, [1, 2])
                for _ in range(2))
    assert (one.success, one.failure, one.phase, one.rise, one.object_id) == (
        two.success, two.failure, two.phase, two.rise, two.object_id)
    assert len(cell.bodies) == len(scene.objects) - int(one.success)


def test_suction_cone_widens_the_suction_approach_only_inside_the_block():
    import math
    from grasp_quality.evaluate import QualityParams
    import push_core.gripper as gripper
    from push_core.gripper import SuctionGripper
    params = QualityParams()
    limit = gripper.MAX_APPROACH_TILT
    with go.suction_cone(params, None) as same:
        assert same is params
    with go.suction_cone(params, 30.0) as wide:
        assert wide.suction.max_approach_angle == pytest.approx(math.radians(30.0))
        assert wide.jaw == params.jaw and gripper.MAX_APPROACH_TILT >= math.radians(30.0)
    assert gripper.MAX_APPROACH_TILT == limit
    with pytest.raises(ValueError, match='max_approach_angle'):
        SuctionGripper(max_approach_angle=math.radians(30.0))
