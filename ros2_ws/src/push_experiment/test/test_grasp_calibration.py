"""The calibration harness: grid fit and summary on known rows, and one real heap."""

from grasp_quality.calibration import expected_calibration_error
import numpy as np
from push_experiment import grasp_calibration as gc
import pytest


def _rows(source, kind, predicted_by_column, outcomes):
    rows = []
    for i, outcome in enumerate(outcomes):
        row = {'source': source, 'gripper': kind, 'outcome': int(outcome),
               'predicted_quality': predicted_by_column['q_s1_f0.1'][i]}
        row.update({c: v[i] for c, v in predicted_by_column.items()})
        rows.append(row)
    return rows


def test_fit_picks_the_setting_with_the_lowest_pooled_ece():
    """Grasps that succeed 80 % of the time: the setting whose re-scored quality is 0.8
    for all of them is calibrated (ECE 0) and must be chosen; the default's 0.4 is off
    by 0.4."""
    outcomes = [1, 1, 1, 1, 0] * 4
    columns = {gc.grid_column(*s): [0.4] * 20 for s in gc.noise_grid()}
    columns[gc.grid_column(0.3, 0.05)] = [0.8] * 20
    rows = (_rows('mesh', 'parallel_jaw', columns, outcomes[:10])
            + _rows('mesh', 'suction', {c: v[10:] for c, v in columns.items()},
                    outcomes[10:]))
    fitted = gc.fit(rows)
    assert set(fitted) == {'mesh'}
    best = fitted['mesh']['best']
    assert (best['pose_scale'], best['friction_sd']) == (0.3, 0.05)
    assert best['pooled'] == pytest.approx(0.0)
    assert fitted['mesh']['default']['pooled'] == pytest.approx(0.4)
    assert fitted['mesh']['n'] == 20
    assert len(fitted['mesh']['grid']) == len(gc.POSE_SCALES) * len(gc.FRICTION_SDS)


def test_summary_names_the_observed_grippers_apart():
    rows = [{'source': s, 'gripper': k, 'predicted_quality': q, 'outcome': o}
            for s in gc.SOURCES for k in gc.GRASP_KINDS
            for q, o in ((0.95, 1), (0.05, 0), (0.55, 1))]
    summary = gc.summarise(rows)
    assert set(summary) == {'parallel_jaw', 'suction', 'observed_parallel_jaw',
                            'observed_suction'}
    s = summary['observed_suction']
    assert s['n'] == 3
    assert s['ece'] == pytest.approx(expected_calibration_error([0.95, 0.05, 0.55], [1, 0, 1]))
    assert [b['n'] for b in s['bins']] == [1, 0, 0, 0, 0, 1, 0, 0, 0, 1]
    assert set(s['bins'][0]) == {'lo', 'hi', 'n', 'mean_predicted', 'success_rate'}


def test_scaled_uncertainty_scales_every_pose_term_of_the_pre_calibration_noise():
    from grasp_quality.grippers import Uncertainty
    u, half = Uncertainty(*gc.PRE_CALIBRATION), gc.scaled_uncertainty(0.5, 0.02)
    assert half.grasp_translation == 0.5 * u.grasp_translation
    assert half.object_rotation == 0.5 * u.object_rotation
    assert half.com_translation == 0.5 * u.com_translation
    assert half.friction_sd == 0.02
    config, observed = gc.phase_settings('fit')
    assert config.quality_uncertainty == gc.PRE_CALIBRATION
    # Observed grasps are chosen by the points model with its defaults (issue 24); its
    # grid scales POINTS_BASE_FIELDS.
    from grasp_quality.grippers import POINTS_UNCERTAINTY
    assert observed.uncertainty == POINTS_UNCERTAINTY
    assert observed.observed_model == 'points'
    # The fit logs the raw robust quality the maps are fitted on; held out, the maps.
    from grasp_quality.calibration import IDENTITY_MAP
    from grasp_quality.grippers import POINTS_JAW_CALIBRATION, POINTS_SUCTION_CALIBRATION
    assert observed.jaw_calibration == IDENTITY_MAP
    assert observed.suction_calibration == IDENTITY_MAP
    assert not observed.jaw_rerank          # the trees are fitted on the raw quality too
    _, held = gc.phase_settings('heldout')
    assert held.jaw_rerank
    assert held.jaw_calibration == POINTS_JAW_CALIBRATION
    assert held.suction_calibration == POINTS_SUCTION_CALIBRATION
    # Issue 24's second pass: the execution error itself, calibrated by a monotone map.
    base = Uncertainty(*gc.POINTS_BASE_FIELDS)
    assert gc.scaled_uncertainty(1.0, 0.1, base) == POINTS_UNCERTAINTY
    with pytest.raises(ValueError, match="got 'tune'"):
        gc.phase_settings('tune')


@pytest.mark.slow_physics
def test_one_heap_executes_every_best_grasp_the_same_way_twice():
    """A real Algorithm-1 heap: both stages and sources, grasps executed in pybullet;
    a picked mesh grasp lifted the object it was aimed at; same seed, same rows. (Heap 1:
    one whose Algorithm-1 run saves it with the 10 deg approach limit.)"""
    first = gc.heap_task(1, 2026, 'heldout')
    assert first['reason'] == '' and first['rows']
    rows = first['rows']
    assert {r['source'] for r in rows} == set(gc.SOURCES)
    assert {r['stage'] for r in rows} == {'start', 'saved'}
    for r in rows:
        assert r['outcome'] in (0, 1) and 0.0 < r['predicted_quality'] <= 1.0
        # The jaws' 10 deg, the cup's 20.
        cone = 10.0 if r['gripper'] == 'parallel_jaw' else 20.0
        assert 0.0 <= r['approach_tilt'] <= cone + 1e-3
        if r['source'] == 'mesh' and r['outcome']:
            assert r['picked_id'] == r['object_id']
    assert 0 < np.mean([r['outcome'] for r in rows]) < 1
    again = gc.heap_task(1, 2026, 'heldout')['rows']
    strip = [{k: v for k, v in r.items() if k != 'exec_wall_s'} for r in rows]
    assert strip == [{k: v for k, v in r.items() if k != 'exec_wall_s'} for r in again]
    # --no-jaw-rerank: the observed jaws' grasps rated by the robust quality and its map
    # rather than the trees (the default), the cups' as they were.
    reranked = gc.heap_task(1, 2026, 'heldout', sources=('observed',), jaw_rerank=False)['rows']

    def kind(rs, gripper):
        return [(r['stage'], r['object_id'], r['predicted_quality']) for r in rs
                if r['source'] == 'observed' and r['gripper'] == gripper]
    assert kind(reranked, 'suction') == kind(rows, 'suction')
    assert kind(reranked, 'parallel_jaw') and kind(reranked, 'parallel_jaw') != kind(
        rows, 'parallel_jaw')


def test_the_observed_cups_cone_is_set_within_the_drivers_limit():
    from grasp_quality.evaluate import QualityParams
    params = QualityParams()
    assert gc.with_suction_cone(params, None) is params
    wide = gc.with_suction_cone(params, 20.0)
    assert wide.suction.max_approach_angle == pytest.approx(np.radians(20.0))
    assert wide.jaw == params.jaw
    with pytest.raises(ValueError, match='max_approach_angle'):
        gc.with_suction_cone(params, 25.0)
    rot = np.array([[1.0, 0, 0], [0, -np.cos(0.2), np.sin(0.2)], [0, -np.sin(0.2), -np.cos(0.2)]])
    assert gc.approach_tilt_deg(rot) == pytest.approx(np.degrees(0.2), abs=1e-3)


def _write(path, rows):
    import csv
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, gc.COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow({c: r.get(c, 0) for c in gc.COLUMNS})


def test_report_pools_disjoint_held_out_runs(tmp_path):
    def row(heap, kind, q, o, phase='heldout'):
        return {'phase': phase, 'source': 'mesh', 'gripper': kind, 'predicted_quality': q,
                'outcome': o, 'heap_id': heap, 'stage': 'saved', 'object_id': 1,
                'picked_id': 1 if o else -1, 'message': 'm'}
    _write(tmp_path / 'a.csv', [row(0, 'suction', 0.9, 1), row(0, 'parallel_jaw', 0.2, 0)])
    _write(tmp_path / 'b.csv', [row(5, 'suction', 0.3, 1)])
    summary = gc.report([tmp_path / 'a.csv', tmp_path / 'b.csv'], tmp_path / 'out')
    assert (summary['grasps'], summary['heaps'], summary['heap_ids']) == (3, 2, [0, 5])
    assert summary['suction']['n'] == 2 and summary['parallel_jaw']['n'] == 1
    assert summary['suction']['ece'] == pytest.approx(0.4)      # (0.1 + 0.7) / 2
    assert (tmp_path / 'out' / 'summary.json').exists()
    assert (tmp_path / 'out' / 'reliability.png').stat().st_size > 1000
    with pytest.raises(ValueError, match='disjoint'):
        gc.report([tmp_path / 'a.csv', tmp_path / 'a.csv'], tmp_path / 'out')
    _write(tmp_path / 'c.csv', [row(9, 'suction', 0.3, 1, phase='fit')])
    with pytest.raises(ValueError, match='held-out rows only'):
        gc.report([tmp_path / 'c.csv'], tmp_path / 'out')


def _fit_rows(q, y, kind='parallel_jaw'):
    return [{'phase': 'fit', 'source': 'observed', 'gripper': kind, 'predicted_quality': a,
             'outcome': b} for a, b in zip(q, y)]


def test_the_calibration_map_is_fitted_per_gripper_and_lowers_the_fits_ece():
    rng = np.random.default_rng(3)
    q = rng.random(400)
    y = (rng.random(400) < 0.2 + 0.5 * q).astype(int)     # overconfident above 0.4
    maps = gc.calibration_maps(_fit_rows(q, y))
    jaw = maps['parallel_jaw']
    assert set(maps) == {'parallel_jaw'}
    assert np.all(np.diff(jaw['knots_x']) > 0) and np.all(np.diff(jaw['knots_y']) > 0)
    assert jaw['after']['ece'] < 0.5 * jaw['before']['ece']
    assert jaw['after']['n'] == 400


def test_feature_aucs_read_which_way_a_feature_separates():
    rows = _fit_rows([0.5] * 6, [1, 1, 1, 0, 0, 0])
    for r, v in zip(rows, [3.0, 2.0, 2.5, 1.0, 0.5, float('nan')]):
        r['f_closing_width'] = v
    out = gc.feature_aucs(rows)['parallel_jaw']
    assert out['closing_width'] == {'auc': 1.0, 'n': 5}
    assert out['predicted_quality'] == 0.5 and out['n'] == 6


@pytest.mark.slow_physics
def test_the_sim_cameras_clouds_are_too_dense_for_the_unseen_fill():
    """The sim PhoXi sees every object with more than ``sparse_points_per_cell`` points
    per cell, so the height map's fill of sparsely seen objects changes none of the
    calibration's or the cell's observations: the maps fitted before it still hold.
    (Should this fail, a camera change made objects sparse: refit the maps.)"""
    from dataclasses import replace
    from grasp_quality.heightmap import HeightMap, HeightMapParams
    from push_sim.sim_cell import SimCell, SimConfig
    with SimCell(SimConfig(with_robot=False)) as cell:
        base = HeightMapParams(camera=tuple(cell.sensor_to_bin[:3]))
        size = cell.config.bin.size
        for heap in (3, 4):
            cell.load_heap(heap, 10)
            objects, _ = gc.observed_objects(cell, [heap, 7], None)
            assert len(objects) >= 5
            pts = [o.points for o in objects]
            seen = HeightMap(pts, None, size, base)
            bare = HeightMap(pts, None, size, replace(base, unseen_gap=0.0))
            assert np.array_equal(seen.label, bare.label)
            assert np.array_equal(seen.occupied, bare.occupied)
            cells = np.bincount(seen.label[(seen.top >= 0) & (seen.label >= 0)])
            per_cell = np.array([len(p) for p in pts]) / cells[:len(pts)]
            assert per_cell.min() > base.sparse_points_per_cell
