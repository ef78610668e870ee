"""scripts/tilt_bins.py, compare_rounds.py and rerank_heldout.py: the selection steps'
arithmetic."""

import csv
import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'scripts'))

import compare_rounds as cr  # noqa: E402, I100
import rerank_heldout as rh  # noqa: E402
import tilt_bins as tb  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _write(path, columns, rows):
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(rows)


def test_tilt_bands_split_grasps_and_the_last_band_holds_the_cones_edge(tmp_path):
    rows = [{'source': 'observed', 'gripper': 'suction', 'approach_tilt': t,
             'predicted_quality': q, 'outcome': y}
            for t, q, y in ((0.0, 0.9, 1), (4.0, 0.2, 0), (12.0, 0.8, 1), (20.0, 0.7, 0),
                            (20.0, 0.1, 0), (19.0, 0.9, 1))]
    rows.append({'source': 'observed', 'gripper': 'parallel_jaw', 'approach_tilt': 0.0,
                 'predicted_quality': 0.5, 'outcome': 1})
    _write(tmp_path / 'g.csv', list(rows[0]), rows)
    out = tb.bands(str(tmp_path / 'g.csv'), [0.0, 10.0, 20.0])
    assert out['grasps'] == 6
    low, high = out['bands']
    assert (low['grasps'], low['success'], low['auc']) == (2, 0.5, 1.0)
    assert high['tilt_deg'] == [10.0, 20.0] and high['grasps'] == 4   # both 20.0 inside
    assert high['success'] == 0.5 and high['auc'] == 1.0


def _rounds(folder, picks, grasps, objects=5):
    folder.mkdir()
    _write(folder / 'rounds.csv', ['scene', 'round_id', 'mode', 'objects', 'picks', 'grasps',
                                   'pushes', 'actions', 'cell_seconds', 'error'],
           [{'scene': 'pile_5', 'round_id': i, 'mode': 'grasp_only', 'objects': objects,
             'picks': p, 'grasps': g, 'pushes': 0, 'actions': g, 'cell_seconds': 30.0,
             'error': ''} for i, (p, g) in enumerate(zip(picks, grasps))])


def test_paired_rounds_difference_and_its_bootstrap(tmp_path):
    _rounds(tmp_path / 'a', [3, 4, 2, 5], [5, 5, 4, 5])
    _rounds(tmp_path / 'b', [4, 5, 3, 5], [5, 5, 4, 5])
    out = cr.compare(str(tmp_path / 'a'), str(tmp_path / 'b'), 'pile_5', 'grasp_only')
    assert out['rounds'] == 4
    assert out['before']['declutter_rate'] == pytest.approx(14 / 20)
    assert out['after']['declutter_rate'] == pytest.approx(17 / 20)
    assert out['paired']['declutter_rate']['mean'] == pytest.approx(3 / 20)
    lo, hi = out['paired']['declutter_rate']['ci95']
    assert 0.0 <= lo <= 3 / 20 <= hi     # every round gains or ties
    assert out['paired']['grasp_success_rate']['mean'] == pytest.approx(17 / 19 - 14 / 19)


def test_rounds_of_different_scenes_are_refused(tmp_path):
    _rounds(tmp_path / 'a', [3], [5])
    _rounds(tmp_path / 'b', [3], [5], objects=6)
    with pytest.raises(ValueError, match='not the same rounds'):
        cr.compare(str(tmp_path / 'a'), str(tmp_path / 'b'), 'pile_5', 'grasp_only')
    with pytest.raises(ValueError, match='no common'):
        cr.compare(str(tmp_path / 'a'), str(tmp_path / 'b'), 'pile_10', 'grasp_only')


def test_the_robust_jaw_quality_recomputed_from_its_logged_inputs(tmp_path):
    """On the fit rows, where the robust quality P itself is logged, P recomputed from
    its logged inputs (q and c re-sampled) ranks the grasps as P does, within 0.02."""
    import json
    fit = (ROOT / 'docs/results/grasp_calibration_points10/diagnosis'
           / 'fit_grasps_2760_3059_cone20.csv')
    out = tmp_path / 'compare.json'
    assert rh.main(['--heldout', str(fit), '--fit', str(fit), '--out', str(out)]) == 0
    check = json.loads(out.read_text())['recomputation_check_on_fit_rows']
    assert check['grasps'] == 1601 and check['correlation'] > 0.95
    assert abs(check['auc_recomputed_p'] - check['auc_logged_p']) < 0.02
    row = {'f_hold_q': float('nan'), 'f_hold_free': 0.5, 'f_seen_width_centre': 0.02,
           'f_depth_below_top': 0.01, 'f_local_top': 0.04}   # as read_rows parses a blank
    assert rh.recomputed([row]).tolist() == [0.0]   # an input missing: no quality
