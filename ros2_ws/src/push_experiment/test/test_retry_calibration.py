"""push_experiment.retry_calibration: grasps on an object that already missed."""

import json

from push_experiment import retry_calibration as rc
import pytest

HEADER = 'scene,round_id,mode,grasp,gripper,predicted_quality,success,target,retried'


def _write(path, rows):
    """rows: (round, quality, picked, target, retried) in grasp order per round."""
    lines = [HEADER]
    count = {}
    for round_id, q, ok, target, retried in rows:
        i = count[round_id] = count.get(round_id, -1) + 1
        lines.append(f'pile_5,{round_id},grasp_only,{i},parallel_jaw,{q},{ok},{target},'
                     f'{retried}')
    path.write_text('\n'.join(lines) + '\n')


def test_a_retry_is_a_grasp_on_an_object_that_missed_earlier_in_its_round(tmp_path):
    _write(tmp_path / 'g.csv', [
        (0, 0.9, False, 3, False),   # object 3 missed
        (0, 0.8, True, 1, False),    # another object
        (0, 0.9, False, 3, True),    # object 3 again: a retry (flagged by the cycle)
        (0, 0.7, True, 3, True),     # and again
        (1, 0.9, True, 3, True),     # another round: a first try (flagged wrongly)
        (1, 0.6, False, '', False),  # closed on nothing: no target, never a retry
        (1, 0.6, True, '', False)])
    rows = rc.read_grasps(str(tmp_path / 'g.csv'))
    again, first = rc.retries(rows)
    assert [(r['round_id'], r['grasp']) for r in again] == [('0', '2'), ('0', '3')]
    assert len(first) == 5
    assert rc.memory(again, first) == {'retries': 2, 'flagged': 3, 'flagged_retries': 2,
                                       'precision': pytest.approx(2 / 3), 'recall': 1.0}


def test_fit_maps_the_retries_and_reports_the_first_tries(tmp_path):
    # 10 retries at 0.9 of which 3 pick, 10 at 0.5 of which 1 picks.
    rows = []
    for r in range(20):
        q = 0.9 if r < 10 else 0.5
        rows += [(r, 0.95, False, 7, False), (r, q, (r % 10) < (3 if r < 10 else 1), 7, True)]
    _write(tmp_path / 'g.csv', rows)
    out = tmp_path / 'calibration.json'
    assert rc.main(['fit', '--grasps', str(tmp_path / 'g.csv'), '--out', str(out)]) == 0
    result = json.loads(out.read_text())
    assert result['n'] == 20
    assert result['map'] == {'predicted': [0.5, 0.9], 'picked': [0.1, 0.3]}
    assert result['retries']['success_rate'] == pytest.approx(0.2)
    assert result['first_tries'] == {'n': 20, 'mean_predicted': pytest.approx(0.95),
                                     'success_rate': 0.0}
    assert result['memory']['precision'] == 1.0


def test_a_log_without_targets_or_retries_is_refused(tmp_path):
    (tmp_path / 'old.csv').write_text('scene,round_id,mode,grasp,predicted_quality,success\n'
                                      'pile_5,0,grasp_only,0,0.5,True\n')
    with pytest.raises(ValueError, match='expected a target column'):
        rc.read_grasps(str(tmp_path / 'old.csv'))
    _write(tmp_path / 'g.csv', [(0, 0.9, True, 1, False)])
    assert rc.main(['fit', '--grasps', str(tmp_path / 'g.csv'), '--out',
                    str(tmp_path / 'c.json')]) == 2


def _rounds(folder, picks):
    folder.mkdir()
    lines = ['scene,round_id,mode,objects,picks,grasps,pushes,actions,cell_seconds,error']
    lines += [f'pile_5,{i},grasp_only,5,{p},5,0,5,30.0,' for i, p in enumerate(picks)]
    (folder / 'rounds.csv').write_text('\n'.join(lines) + '\n')


def test_compare_pairs_the_rounds_of_the_two_runs(tmp_path):
    _rounds(tmp_path / 'with', [5, 4, 3])
    _rounds(tmp_path / 'without', [4, 4, 2])
    out = tmp_path / 'compare.json'
    assert rc.main(['compare', '--with-map', str(tmp_path / 'with'), '--without-map',
                    str(tmp_path / 'without'), '--out', str(out)]) == 0
    summary = json.loads(out.read_text())['scenes']['pile_5']['grasp_only']
    assert summary['rounds'] == 3
    assert summary['modes']['grasp_only']['declutter_rate'] == pytest.approx(12 / 15)
    assert summary['modes']['grasp_only without retry map']['declutter_rate'] == \
        pytest.approx(10 / 15)
    assert summary['paired']['grasp_only']['declutter_rate']['mean'] == pytest.approx(2 / 15)
    assert rc.main(['compare', '--with-map', str(tmp_path / 'with'), '--out',
                    str(out)]) == 2


def test_the_committed_fit_refits_and_is_not_the_cycle_default():
    """Held out it picked one object fewer (retry_memory/README.md): the default is the
    identity, the committed fit stays reproducible."""
    import pathlib
    from push_cell.params import RETRY_CALIBRATION
    folder = pathlib.Path(__file__).parents[4] / 'docs' / 'results' / 'retry_memory' / 'fit'
    result = json.loads((folder / 'calibration.json').read_text())
    assert result['command'] == 'fit' and result['n'] == 147
    assert RETRY_CALIBRATION == ((0.0, 1.0), (0.0, 1.0))
    again = rc.report(rc.read_grasps(str(folder / 'grasps.csv')), 'fit')
    assert again['map'] == result['map']


def test_check_takes_a_fit_json_s_map_and_refuses_a_bad_one(tmp_path):
    _write(tmp_path / 'g.csv', [(0, 0.9, False, 7, False), (0, 0.9, True, 7, True)])
    (tmp_path / 'fit.json').write_text(json.dumps({'map': {'predicted': [0.9],
                                                           'picked': [0.25]}}))
    out = tmp_path / 'check.json'
    assert rc.main(['check', '--grasps', str(tmp_path / 'g.csv'), '--map',
                    str(tmp_path / 'fit.json'), '--out', str(out)]) == 0
    result = json.loads(out.read_text())
    assert result['map'] == {'predicted': [0.9], 'picked': [0.25]}
    assert result['calibrated']['mean_predicted'] == pytest.approx(0.25)
    (tmp_path / 'bad.json').write_text(json.dumps({'map': {'predicted': [0.9, 0.5],
                                                           'picked': [0.2, 0.3]}}))
    with pytest.raises(ValueError):
        rc.read_map(str(tmp_path / 'bad.json'))
