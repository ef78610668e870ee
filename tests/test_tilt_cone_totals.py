"""scripts/tilt_cone_check.py's totals: objects some candidate takes per suction cone."""

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'scripts'))

import tilt_cone_check as tc  # noqa: E402, I100


def test_totals_count_objects_taken_by_either_gripper_and_the_cones_changes():
    rows = [{'round': 0, 'objects': 5, 'jaw': [1], 'suction': {'10.0': [0, 1], '30.0': [1, 2, 3]}},
            {'round': 1, 'objects': 4, 'jaw': [], 'suction': {'10.0': [2], '30.0': []}}]
    t = tc.totals(rows, (10.0, 30.0))
    assert (t['rounds'], t['objects'], t['by_jaw']) == (2, 9, 1)
    assert t['cones']['10.0'] == {'taken': 3, 'taken_rate': round(3 / 9, 4), 'by_suction': 3,
                                  'gained': 0, 'lost': 0}
    # round 0: {1, 2, 3} against {0, 1}: +2, -1; round 1: {} against {2}: -1
    assert t['cones']['30.0'] == {'taken': 3, 'taken_rate': round(3 / 9, 4), 'by_suction': 3,
                                  'gained': 2, 'lost': 2}


@pytest.mark.parametrize('argv', [['--rounds', '0'], ['--cones', '0'], ['--cones', '100']])
def test_bad_arguments_are_refused(argv, tmp_path):
    with pytest.raises(SystemExit) as err:
        tc.main(argv + ['--out', str(tmp_path / 'x.json')])
    assert err.value.code == 2


def test_demo_ceiling_refuses_a_cone_outside_0_to_90_deg(tmp_path):
    import demo_ceiling
    for cone in ('0', '95'):
        with pytest.raises(SystemExit) as err:
            demo_ceiling.main(['--suction-cone', cone, '--out', str(tmp_path / 'x.json')])
        assert err.value.code == 2
