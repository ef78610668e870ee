"""push_experiment.push_value_calibration: the value rule's Psi_p against executed pushes."""

import json
import pathlib

from push_cell.decision import PUSH_CALIBRATION
from push_experiment import push_value_calibration as pvc
import pytest

RESULTS = pathlib.Path(__file__).parents[4] / 'docs' / 'results' / 'clutter_removal'


def _write_pushes(path, rows):
    lines = ['scene,round_id,mode,push,predicted,picked_next']
    lines += [f'hard_heaps,{i},value:sim_lookahead,0,{p},{o}' for i, (p, o) in enumerate(rows)]
    path.write_text('\n'.join(lines) + '\n')


def test_fit_pools_an_overconfident_unranked_prediction_into_its_success_rate(tmp_path):
    # 20 pushes at 0.9 and 20 at 0.95, 4 picks in each: one knot at their rate 0.2.
    rows = [(0.9, int(i < 4)) for i in range(20)] + [(0.95, int(i < 4)) for i in range(20)]
    _write_pushes(tmp_path / 'pushes.csv', rows)
    predicted, picked = pvc.read_pushes(str(tmp_path / 'pushes.csv'))
    result = pvc.fit(predicted, picked)
    assert result['map'] == {'predicted': [0.925], 'picked': [0.2]}
    assert result['raw']['ece'] == pytest.approx(0.725, abs=1e-9)
    assert result['calibrated']['ece'] == pytest.approx(0.0, abs=1e-9)
    assert result['raw']['auc'] == pytest.approx(0.5)


def test_fit_keeps_a_ranking_prediction_as_two_knots(tmp_path):
    rows = [(0.3, int(i < 2)) for i in range(10)] + [(0.8, int(i < 7)) for i in range(10)]
    _write_pushes(tmp_path / 'pushes.csv', rows)
    result = pvc.fit(*pvc.read_pushes(str(tmp_path / 'pushes.csv')))
    assert result['map'] == {'predicted': [0.3, 0.8], 'picked': [0.2, 0.7]}
    assert result['calibrated']['ece'] == pytest.approx(0.0, abs=1e-9)
    assert result['raw']['ece'] == pytest.approx(0.1, abs=1e-9)


def test_cli_check_applies_the_cycle_default_and_refuses_an_empty_file(tmp_path):
    _write_pushes(tmp_path / 'pushes.csv', [(0.9375, 1), (0.9375, 0), (0.875, 0)])
    out = tmp_path / 'calibration.json'
    assert pvc.main(['check', '--pushes', str(tmp_path / 'pushes.csv'),
                     '--out', str(out)]) == 0
    result = json.loads(out.read_text())
    assert result['map'] == {'predicted': list(PUSH_CALIBRATION[0]),
                             'picked': list(PUSH_CALIBRATION[1])}
    assert result['calibrated']['mean_predicted'] == pytest.approx(PUSH_CALIBRATION[1][0])
    assert result['raw']['success_rate'] == pytest.approx(1 / 3)
    (tmp_path / 'empty.csv').write_text('scene,round_id,mode,push,predicted,picked_next\n')
    with pytest.raises(ValueError, match='expected at least one push'):
        pvc.read_pushes(str(tmp_path / 'empty.csv'))


def test_the_committed_fit_is_the_cycle_default():
    result = json.loads((RESULTS / 'push_calibration' / 'calibration.json').read_text())
    assert result['command'] == 'fit' and result['n'] == 88
    assert tuple(result['map']['predicted']) == PUSH_CALIBRATION[0]
    assert tuple(result['map']['picked']) == PUSH_CALIBRATION[1]
    # Refitting the committed pushes gives the same map.
    again = pvc.fit(*pvc.read_pushes(str(RESULTS / 'push_calibration' / 'pushes.csv')))
    assert again['map'] == result['map']
