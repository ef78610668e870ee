"""Clutter removal: metrics and paired bootstrap on hand-made rounds (known answers), the
stop rule, ejected objects, scene placement, the VGN-layout loader, argument errors, and
one small end-to-end run in pybullet."""

import csv
import json
import os

import numpy as np
from push_cell.cycle import CycleCounters, stop_reason
from push_experiment import clutter_metrics as metrics
from push_experiment import clutter_removal as cr
from push_experiment import clutter_scenes as scenes
import pytest


def row(round_id, mode, objects, picks, grasps, pushes, seconds, error=''):
    return {'scene': 's', 'round_id': round_id, 'mode': mode, 'objects': objects,
            'picks': picks, 'grasps': grasps, 'pushes': pushes, 'actions': grasps + pushes,
            'cell_seconds': seconds, 'error': error}


ROWS = [row(0, 'grasp_only', 5, 5, 5, 0, 30.0), row(0, 'threshold:p', 5, 5, 6, 1, 45.0),
        row(1, 'grasp_only', 4, 1, 3, 0, 18.0), row(1, 'threshold:p', 4, 4, 4, 2, 42.0),
        # round 2 failed in one mode: left out of every mode and of the pairs
        row(2, 'grasp_only', 3, 3, 3, 0, 10.0), row(2, 'threshold:p', 3, 0, 0, 0, 0.0, 'boom')]


def test_rates_known_answers():
    s = metrics.scene_summary(ROWS, ['grasp_only', 'threshold:p'], resamples=2000, seed=1)
    assert s['rounds'] == 2 and list(s['paired']) == ['threshold:p']
    assert s['modes']['grasp_only'] == pytest.approx({
        'grasp_success_rate': 6 / 8, 'declutter_rate': 6 / 9, 'completion_rate': 0.5,
        'action_efficiency': 6 / 8, 'picks_per_hour': 6 * 3600 / 48, 'grasps': 8,
        'pushes': 0})
    assert s['modes']['threshold:p'] == pytest.approx({
        'grasp_success_rate': 9 / 10, 'declutter_rate': 1.0, 'completion_rate': 1.0,
        'action_efficiency': 9 / 13, 'picks_per_hour': 9 * 3600 / 87, 'grasps': 10,
        'pushes': 3})
    d = s['paired']['threshold:p']
    assert set(d) == set(metrics.RATES)
    assert d['completion_rate']['mean'] == pytest.approx(0.5)
    # Two rounds: completion differs by 0 (round 0) and 1 (round 1), so the resampled
    # differences are 0, 0.5 or 1 and the interval spans exactly [0, 1].
    assert d['completion_rate']['ci95'] == pytest.approx([0.0, 1.0])
    assert d['declutter_rate']['mean'] == pytest.approx(1.0 - 6 / 9)
    again = metrics.scene_summary(list(reversed(ROWS)), ['grasp_only', 'threshold:p'],
                                  resamples=2000, seed=1)
    assert json.dumps(again) == json.dumps(s)     # same seed, same numbers, any order


def test_paired_of_identical_modes_is_zero_and_no_action_is_no_rate():
    rng = np.random.default_rng(4)
    rows = [row(i, 'grasp_only', 5, int(p), int(p) + 1, 0, 20.0)
            for i, p in enumerate(rng.integers(0, 6, 30))]
    same = [dict(r, mode='threshold:p') for r in rows]
    s = metrics.scene_summary(rows + same, ['grasp_only', 'threshold:p'], resamples=300)
    for rate in metrics.RATES:
        assert s['paired']['threshold:p'][rate] == {'mean': 0.0, 'ci95': [0.0, 0.0]}
    idle = metrics.mode_metrics([row(0, 'grasp_only', 3, 0, 0, 0, 0.0)])
    assert idle['grasp_success_rate'] == 0.0 and idle['picks_per_hour'] == 0.0
    assert idle['completion_rate'] == 0.0 and idle['declutter_rate'] == 0.0
    with pytest.raises(ValueError, match="expected the reference mode 'grasp_only'"):
        metrics.scene_summary(ROWS, ['threshold:p'])


def test_summary_keys_are_the_public_contract():
    s = metrics.summarize(ROWS, ['grasp_only', 'threshold:p'], ['s', 'empty'], resamples=50)
    assert list(s) == ['scenes'] and list(s['scenes']) == ['s', 'empty']
    scene = s['scenes']['s']
    assert list(scene) == ['rounds', 'modes', 'paired']
    assert list(scene['modes']['grasp_only']) == list(metrics.RATES) + ['grasps', 'pushes']
    assert list(scene['paired']['threshold:p']['picks_per_hour']) == ['mean', 'ci95']
    assert s['scenes']['empty'] == {'rounds': 0, 'modes': {
        m: {**{k: pytest.approx(float('nan'), nan_ok=True) for k in metrics.RATES},
            'grasps': 0, 'pushes': 0} for m in ('grasp_only', 'threshold:p')},
        'paired': {}}


def test_a_push_pays_when_the_next_action_picks():
    steps = [{'action': 'push', 'success': True, 'predicted': 0.8},
             {'action': 'grasp', 'success': True, 'predicted': None},
             {'action': 'push', 'success': False, 'predicted': 0.9},   # refused: no row
             {'action': 'push', 'success': True, 'predicted': 0.4},
             {'action': 'push', 'success': True, 'predicted': 0.3},
             {'action': 'grasp', 'success': False, 'predicted': None},
             {'action': 'push', 'success': True, 'predicted': 0.2}]   # the round ended
    assert metrics.push_outcomes(steps) == [(0.8, 1), (0.4, 0), (0.3, 0), (0.2, 0)]
    assert metrics.push_outcomes([]) == []
    rows = [{'scene': 's', 'mode': m, 'predicted': p, 'picked_next': o}
            for m, p, o in (('value:x', 0.9, 1), ('value:x', 0.8, 1), ('value:x', 0.1, 0),
                            ('threshold:y', 0.5, 1))]
    cal = metrics.push_calibration(rows, ['grasp_only', 'threshold:y', 'value:x', 'value:z'])
    # only value modes: a threshold policy's score is no predicted pick chance
    assert list(cal) == ['value:x']
    assert cal['value:x']['n'] == 3 and cal['value:x']['auc'] == 1.0
    assert cal['value:x']['ece'] == pytest.approx((0.1 + 0.2 + 0.1) / 3)
    s = metrics.summarize(ROWS, ['grasp_only', 'threshold:p'], ['s'], resamples=20,
                          pushes=rows)
    assert s['scenes']['s']['push_calibration'] == {}


def test_one_stop_rule_ejections_and_still_pushes_are_failures():
    c = CycleCounters()
    c.record_grasp(True)
    c.record_ejected(1)             # a pick that threw another object out
    assert (c.picks, c.ejected, c.failures, c.consecutive_failures) == (1, 1, 1, 1)
    assert stop_reason(c, 3, 50, 2) is None
    c.record_push(True, moved=False)    # a push that moved nothing
    assert stop_reason(c, 3, 50, 2) == '2 consecutive failures (max_consecutive_failures 2)'
    assert stop_reason(c, 0, 50, 2) == 'bin clear'
    c.record_ejected(0)
    assert c.failures == 1
    with pytest.raises(ValueError, match='ejected objects >= 0'):
        c.record_ejected(-1)
    assert cr.cycle_params_of('grasp_only', max_consecutive_failures=2
                              ).max_consecutive_failures == 2


def test_grasp_only_grasps_whatever_the_quality():
    from push_cell.decision import before_planning
    for q in (0.0, 0.01, 0.2):
        assert before_planning(q, 'grasp_only', 0.5).action == 'grasp'


def test_ejected_objects_from_the_sim_state():
    bin_size = (0.4, 0.3, 0.1)
    inside = [0.0, 0.0, 0.02, 0, 0, 0, 1]
    poses = {0: inside, 1: [0.25, 0.0, 0.02, 0, 0, 0, 1], 3: [0.0, -0.16, 0.0, 0, 0, 0, 1]}
    # 1 and 3 are outside the walls, 2 was removed by the sim, 4 was picked
    assert scenes.ejected_objects([0, 1, 2, 3, 4], poses, 4, bin_size) == [1, 2, 3]
    assert scenes.ejected_objects([0], {0: inside}, None, bin_size) == []
    assert scenes.ejected_objects([0, 4], {0: inside}, None, bin_size) == [4]


def test_pile_is_a_cluster_and_packed_objects_do_not_touch():
    rng = np.random.default_rng(7)
    bin_size = (0.4, 0.3, 0.1)
    sizes = rng.uniform(0.04, 0.12, 10)
    p = scenes.pile_positions(rng, sizes, bin_size)
    assert p.shape == (10, 3)
    assert np.linalg.norm(p[:, :2] - p[:, :2].mean(axis=0), axis=1).max() <= 2 * 0.05
    assert np.all(np.diff(p[:, 2]) > 0) and p[0, 2] > bin_size[2]
    radii = np.full(8, 0.03)
    xy = scenes.packed_positions(rng, radii, bin_size)
    ok = ~np.isnan(xy[:, 0])
    d = np.linalg.norm(xy[ok, None] - xy[None, ok], axis=-1)[~np.eye(ok.sum(), dtype=bool)]
    assert ok.sum() >= 6 and d.min() >= 0.06 + scenes.PACKED_GAP
    assert np.all(np.abs(xy[ok]) <= np.array([0.2, 0.15]) - 0.03)
    too_big = scenes.packed_positions(rng, [0.2], bin_size)
    assert np.isnan(too_big).all()


def write_object(folder, name, mesh=True, mass=True):
    import trimesh
    if mesh:
        trimesh.creation.box((0.04, 0.03, 0.02)).export(os.path.join(folder, f'{name}.obj'))
    inertial = ('<inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" '
                'iyy="1e-4" iyz="0" izz="1e-4"/></inertial>') if mass else ''
    geometry = f'<geometry><mesh filename="{name}.obj"/></geometry>'
    with open(os.path.join(folder, f'{name}.urdf'), 'w') as f:
        f.write(f'<?xml version="1.0"?><robot name="{name}"><link name="base">{inertial}'
                f'<contact><lateral_friction value="0.8"/></contact>'
                f'<visual>{geometry}</visual><collision>{geometry}</collision>'
                f'</link></robot>')


def write_comb(folder):
    """A 60 mm square block (wider than the jaws' 50 mm stroke) whose top is ten 2 mm
    ridges, 8 mm high, 6 mm apart: no cup rim lies flat on it, so observed Q_o* is 0
    while suction grasps on it collide with nothing."""
    import trimesh
    parts = [trimesh.creation.box((0.06, 0.06, 0.02))]
    for i in range(10):
        ridge = trimesh.creation.box((0.002, 0.06, 0.008))
        ridge.apply_translation((-0.027 + 0.006 * i, 0.0, 0.014))
        parts.append(ridge)
    trimesh.util.concatenate(parts).export(os.path.join(folder, 'comb.obj'))
    geometry = '<geometry><mesh filename="comb.obj"/></geometry>'
    with open(os.path.join(folder, 'comb.urdf'), 'w') as f:
        f.write('<?xml version="1.0"?><robot name="comb"><link name="base"><inertial>'
                '<mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" '
                'iyz="0" izz="1e-4"/></inertial><contact><lateral_friction value="0.8"/>'
                f'</contact><visual>{geometry}</visual><collision>{geometry}</collision>'
                '</link></robot>')


@pytest.mark.slow_physics
def test_grasp_only_executes_a_grasp_of_quality_0_threshold_does_not(tmp_path):
    """Issue 26: grasp_only takes its best collision-free grasp whatever its quality;
    threshold mode keeps Q_o* 0 as no grasp worth taking (one object: no push either)."""
    write_comb(tmp_path)
    argv = ['--scene', 'packed_1', '--rounds', '1', '--modes', 'grasp_only',
            'threshold:boundary_shear', '--objects', str(tmp_path), '--out',
            str(tmp_path / 'out')]
    assert cr.main(argv) == 0
    with open(tmp_path / 'out' / 'grasps.csv') as f:
        grasps = list(csv.DictReader(f))
    with open(tmp_path / 'out' / 'rounds.csv') as f:
        rounds = {r['mode']: r for r in csv.DictReader(f)}
    assert [(g['mode'], g['gripper'], float(g['predicted_quality'])) for g in grasps] == [
        ('grasp_only', 'suction', 0.0)]
    threshold = rounds['threshold:boundary_shear']
    assert (threshold['grasps'], threshold['actions']) == ('0', '0')
    assert threshold['stop_reason'].startswith('nothing to do: no grasp found')


def test_vgn_layout_loader(tmp_path):
    for name in ('b_box', 'a_box'):
        write_object(tmp_path, name)
    objects = scenes.load_object_set(str(tmp_path))
    assert [os.path.basename(o.path) for o in objects] == ['a_box.urdf', 'b_box.urdf']
    with pytest.raises(ValueError, match='not a directory'):
        scenes.load_object_set(str(tmp_path / 'nope'))
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(ValueError, match=r'expected URDF files \(\*.urdf\)'):
        scenes.load_object_set(str(empty))
    write_object(empty, 'lost', mesh=False)
    with pytest.raises(ValueError, match="mesh 'lost.obj'"):
        scenes.load_object_set(str(empty))
    os.remove(empty / 'lost.urdf')
    write_object(empty, 'light', mass=False)
    with pytest.raises(ValueError, match='expected a mass'):
        scenes.load_object_set(str(empty))
    (empty / 'light.urdf').write_text('<robot')
    with pytest.raises(ValueError, match='readable URDF'):
        scenes.load_object_set(str(empty))


@pytest.mark.parametrize('argv, words', [
    (['--scene', 'heap'], "expected a scene 'pile'"),
    (['--scene', 'pile_x'], "got 'pile_x'"),
    (['--scene', 'pile_0'], 'at least 1 object'),
    (['--scene', 'pile', '--rounds', '0'], '--rounds >= 1'),
    (['--scene', 'pile', '--workers', '0'], '--workers >= 1'),
    (['--scene', 'pile', '--seed', '-1'], '--seed >= 0'),
    (['--scene', 'pile', '--max-failures', '0'], '--max-failures >= 1'),
    (['--rounds', '2'], 'at least one scene'),
    (['--scene', 'pile', '--modes', 'value:boundary_shear'], 'predicts Q_o'),
    (['--scene', 'pile', '--modes', 'threshold:nope'], 'nope'),
    (['--scene', 'pile', '--objects', '/nonexistent'], 'not a directory'),
    (['--scene', 'pile', '--objects', '.', '--hard-heaps', '3'], 'no hard_heaps'),
    (['--scene', 'pile', '--retry-map', '/nonexistent.json'], 'expected a retry map json'),
])
def test_bad_arguments_exit_2_naming_the_problem(argv, words, capsys, tmp_path):
    assert cr.main(argv + ['--out', str(tmp_path)]) == 2
    assert words in capsys.readouterr().err
    assert not os.listdir(tmp_path)


def test_tasks_interleave_scenes_and_seeds_are_stable():
    tasks = cr.round_tasks(['pile_5', 'packed_3', 'hard_heaps'], 2, 3, 26, 5)
    assert [(t['scene'], t['round_id']) for t in tasks] == [
        ('pile_5', 0), ('packed_3', 0), ('hard_heaps', 0), ('pile_5', 1), ('packed_3', 1),
        ('hard_heaps', 1), ('hard_heaps', 2)]
    assert [t['n'] for t in tasks[:2]] == [5, 3]
    assert cr.round_seed(26, 'pile_5', 1) == cr.round_seed(26, 'pile_5', 1)
    assert len({cr.round_seed(26, s, 0) for s in ('pile_5', 'pile_10', 'packed_5')}) == 3
    from push_experiment.runner import heap_seed
    assert tasks[2]['seed'] == heap_seed(26, 0)     # the cell-cycle study's heaps


@pytest.mark.slow_physics
def test_end_to_end_one_round_two_modes_same_numbers(tmp_path):
    write_object(tmp_path, 'box')
    one = ['--scene', 'pile_1', '--rounds', '1', '--modes', 'grasp_only', '--objects',
           str(tmp_path), '--out', str(tmp_path / 'one')]
    assert cr.main(one) == 0
    single = json.loads((tmp_path / 'one' / 'summary.json').read_text())
    assert list(single) == ['scenes', 'modes']        # an --objects run of one scene
    assert single['modes'] == single['scenes']['pile_1']['modes']
    argv = ['--scene', 'pile_2', 'packed_2', '--rounds', '1', '--seed', '3', '--modes',
            'grasp_only', 'threshold:boundary_shear', '--objects', str(tmp_path)]
    assert cr.main(argv + ['--out', str(tmp_path / 'a')]) == 0
    out = tmp_path / 'a'
    assert sorted(os.listdir(out)) == ['config.json', 'grasps.csv', 'pushes.csv',
                                       'rounds.csv', 'summary.json']
    summary = json.loads((out / 'summary.json').read_text())
    assert list(summary) == ['scenes']              # two scenes: no top-level copy
    assert list(summary['scenes']) == ['pile_2', 'packed_2']
    for scene in summary['scenes'].values():
        assert scene['rounds'] == 1
        assert set(scene['modes']) == {'grasp_only', 'threshold:boundary_shear'}
        assert list(scene['modes']['grasp_only']) == list(metrics.RATES) + ['grasps',
                                                                            'pushes']
        assert set(scene['paired']['threshold:boundary_shear']) == set(metrics.RATES)
    with open(out / 'rounds.csv') as f:
        rounds = list(csv.DictReader(f))
    assert len(rounds) == 4 and not any(r['error'] for r in rounds)
    for r in rounds:
        assert int(r['objects']) == 2 and int(r['picks']) + int(r['ejected']) <= 2
        assert int(r['grasps']) + int(r['pushes']) <= int(r['actions'])
        assert float(r['cell_seconds']) >= float(r['motion_seconds']) > 0.0
    with open(out / 'grasps.csv') as f:
        grasps = list(csv.DictReader(f))
    assert len(grasps) == sum(int(r['grasps']) for r in rounds)
    with open(out / 'pushes.csv') as f:
        pushes = list(csv.DictReader(f))
    assert len(pushes) == sum(int(r['pushes']) for r in rounds)
    assert all(g['gripper'] in ('parallel_jaw', 'suction') for g in grasps)
    assert all((g['success'] == 'True') == (g['failure'] == '') for g in grasps)
    config = json.loads((out / 'config.json').read_text())
    assert config['complete'] and config['seeds']['master'] == 3
    assert {'commit', 'dirty'} <= set(config['source']) and config['machine']['cpus']
    # the same seed: the same rounds (cell and wall times are measured, not seeded)
    assert cr.main(argv + ['--out', str(tmp_path / 'b')]) == 0

    def numbers(folder):
        with open(folder / 'rounds.csv') as f:
            return [{k: v for k, v in r.items() if 'seconds' not in k}
                    for r in csv.DictReader(f)]
    assert numbers(tmp_path / 'b') == numbers(out)


def test_a_round_whose_scene_cannot_be_built_is_recorded_not_raised():
    """pile_10 round 53 of seed 27 draws random_urdfs/168, whose mesh is NaN: the round is
    an error in every mode (left out of the summary), and the run goes on."""
    task = {'scene': 'pile_10', 'round_id': 53, 'seed': cr.round_seed(27, 'pile_10', 53),
            'kind': 'pile', 'n': 10}
    records, grasps, pushes = cr.run_round_task(task, ['grasp_only', 'threshold:p'], {},
                                                None)
    assert [r['mode'] for r in records] == ['grasp_only', 'threshold:p']
    assert all(r['error'].startswith('the scene could not be built: ValueError')
               for r in records)
    assert (grasps, pushes) == ([], [])


@pytest.mark.slow_physics
def test_jaw_rerank_reaches_the_rounds_grasp_quality():
    from push_experiment.config import StudyConfig
    from push_experiment.rollout import StudyWorld

    def quality(*flags):
        return cr.quality_of(cr.parse_args(['--scene', 'pile', *flags, '--out', 'x'])[0])
    assert quality('--jaw-rerank') == {'jaw_rerank': True}
    assert quality('--no-jaw-rerank') == {'jaw_rerank': False}
    assert quality() == {}
    world = StudyWorld(StudyConfig())
    try:
        assert cr.round_io(world.cell, 1, {}).quality.jaw_rerank   # the node's default
        assert not cr.round_io(world.cell, 1, quality('--no-jaw-rerank')).quality.jaw_rerank
    finally:
        world.close()


def test_the_retry_map_options_set_the_cycle_parameters(tmp_path):
    (tmp_path / 'fit.json').write_text(json.dumps({'map': {'predicted': [0.5, 0.9],
                                                           'picked': [0.3, 0.6]}}))
    args, _, _, overrides = cr.parse_args(['--scene', 'pile', '--retry-map',
                                           str(tmp_path / 'fit.json'), '--out', 'x'])
    params = cr.cycle_params_of('grasp_only', **overrides)
    assert params.retry_calibration == ((0.5, 0.9), (0.3, 0.6))
    _, _, _, off = cr.parse_args(['--scene', 'pile', '--no-retry-map', '--out', 'x'])
    assert cr.cycle_params_of('grasp_only', **off).retry_calibration == ((0.0, 1.0),
                                                                         (0.0, 1.0))


@pytest.mark.slow_physics
def test_the_sim_camera_sees_a_thin_object_as_a_raised_floor_patch():
    """random_urdfs 297 as `pile_5` round 12 of seed 26 leaves it (a curved disc 2 to 3
    mm high, floor to the segmentation) is a raised floor patch to segmentation_node's
    empty check in the sim camera's frame; the same bin emptied is none (its fused
    noise stays far below min_thin_height). The studies' in-process cell (StudyIO) makes
    the node's check: no scene with the disc, an empty one without it."""
    from dataclasses import replace
    import pybullet as pb
    from push_experiment.cell_cycle_study import SCAN_MULTIPLIER, StudyIO, StudyStepError
    from push_perception import sanity
    from push_perception.pipeline import segment_cloud, SegmentationConfig
    from push_perception.segmentation_node import SegmentationNodeParams
    from push_experiment.config import StudyConfig
    from push_experiment.rollout import StudyWorld
    from push_sim import camera
    node = SegmentationNodeParams()
    world = StudyWorld(StudyConfig())      # the study's world (run_round_task's), private
    cell = world.cell
    try:
        task = next(t for t in cr.round_tasks(['pile_5'], 13, 0, 26, 5) if t['round_id'] == 12)
        scene = cr.start_scene(cell, task, None)
        scenes.load_round(cell, scene)
        thin = [i for i, (spec, _) in enumerate(scene.objects) if spec.index == 297]
        assert len(thin) == 1
        seg = SegmentationConfig(bin_size=tuple(cell.config.bin.size),
                                 sensor_to_bin=tuple(cell.sensor_to_bin))
        cam = replace(cell.config.camera, scan_multiplier=SCAN_MULTIPLIER)

        def frame():
            pts, _ = camera.render_cloud(cell.client, cam,
                                         camera.scan_generators([26, 12], SCAN_MULTIPLIER))
            cols = tuple(pts[..., k] for k in range(3))
            return segment_cloud(pts, seg), sanity.raised_patch(
                cols, seg.sensor_to_bin, seg.bin_size, seg.floor_band, seg.wall_margin,
                node.min_thin_height, node.min_floor_hole)

        for i in sorted(cell.bodies):
            if i not in thin:
                pb.removeBody(cell.bodies.pop(i), physicsClientId=cell.client)
        objects, found = frame()
        assert objects == [] and found is not None and 0.0015 < found.height < 0.004
        with pytest.raises(StudyStepError, match='no scene: .*stands .* mm above it'):
            StudyIO(cell, 12, cell.config.bin.size).current_scene()
        pb.removeBody(cell.bodies.pop(thin[0]), physicsClientId=cell.client)
        objects, found = frame()
        assert objects == [] and found is None
        assert StudyIO(cell, 12, cell.config.bin.size).current_scene() == []
    finally:
        world.close()
