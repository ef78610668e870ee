"""Committed states of a study: heaps file, --heaps-file re-runs, after states, sensitivity.

A real two-heap study (sim, planner, grasp quality) is run once; its saved states are
then re-run and re-scored.
"""

import io
import json
import os

import numpy as np
import pandas as pd
from push_experiment import cli, sensitivity, states
from push_experiment.config import StudyConfig
from push_experiment.dataset import Scenario
from push_experiment.quality import evaluate_state_quality
from push_experiment.rollout import StudyWorld
import pytest

POLICIES = ['quasi_random', 'boundary_shear', 'free_space']
SMALL = ['--policies', *POLICIES, '--n-objects', '4', '6', '--grasps-per-object', '30',
         '--quality-samples', '16', '--no-progress', '--no-images']
TIMED = ['plan_time_ms']


def study(out, *extra, heaps=2, seed=5) -> int:
    args = cli.build_parser().parse_args(
        ['--heaps', str(heaps), '--seed', str(seed), '--out', str(out), *SMALL, *extra])
    return cli.run(args, stdout=io.StringIO())


@pytest.fixture(scope='module')
def first(tmp_path_factory):
    out = tmp_path_factory.mktemp('first')
    assert study(out) == 0
    return out


def rows(out) -> pd.DataFrame:
    return pd.read_csv(os.path.join(out, 'rollouts.csv')).drop(columns=TIMED)


@pytest.mark.slow_physics
def test_the_heaps_file_holds_every_heap_and_its_noise_floor(first):
    header, lines = states.read_heaps_file(str(first / states.HEAPS_FILE))
    config = StudyConfig.from_dict(header['config'])
    assert config.policies == tuple(POLICIES) and header['master_seed'] == 5
    assert header['dataset'] == states.dataset_settings(config)
    assert header['quality']['num_samples'] == 16
    assert sorted(lines) == [0, 1]
    df = rows(first)
    for h, line in lines.items():
        scenario = Scenario.from_dict(line['scenario'])
        before = df[df['heap_id'] == h]['q_overall_before'].unique()
        assert before.tolist() == [scenario.quality.overall]
        assert len(line['noise_floor']) == 1 + states.NOISE_FLOOR_REPEATS
        assert line['noise_floor'][0] == scenario.quality.overall
    # the gzip stream carries no time stamp: same content, same bytes
    raw = (first / states.HEAPS_FILE).read_bytes()
    assert raw[4:8] == b'\0\0\0\0'
    stats = json.loads((first / 'stats.json').read_text())
    assert stats['reviewer']['noise_floor']['all']['n_heaps'] == 2


@pytest.mark.slow_physics
def test_a_rerun_from_the_heaps_file_gives_identical_rows(first, tmp_path):
    assert study(tmp_path, '--heaps-file', str(first / states.HEAPS_FILE)) == 0
    pd.testing.assert_frame_equal(rows(first), rows(tmp_path))
    for name in (states.HEAPS_FILE, states.AFTER_STATES_FILE):
        assert (first / name).read_bytes() == (tmp_path / name).read_bytes(), name
    config = json.loads((tmp_path / 'config.json').read_text())
    assert config['heaps_file'] == str(first / states.HEAPS_FILE)


@pytest.mark.slow_physics
def test_the_heaps_file_is_refused_for_other_heaps(first, tmp_path):
    path = str(first / states.HEAPS_FILE)
    args = cli.build_parser().parse_args(
        ['--heaps', '2', '--seed', '6', '--out', str(tmp_path), *SMALL, '--heaps-file', path])
    with pytest.raises(ValueError, match='master seed mismatch'):
        cli.run(args, stdout=io.StringIO())
    args = cli.build_parser().parse_args(
        ['--heaps', '3', '--seed', '5', '--out', str(tmp_path), *SMALL, '--heaps-file', path])
    with pytest.raises(ValueError, match='expected heap 2 in'):
        cli.run(args, stdout=io.StringIO())
    args = cli.build_parser().parse_args(
        ['--heaps', '2', '--seed', '5', '--out', str(tmp_path), *SMALL, '--heaps-file', path,
         '--quality-threshold', '0.4'])
    with pytest.raises(ValueError, match='quality_threshold'):
        cli.run(args, stdout=io.StringIO())


@pytest.mark.slow_physics
def test_after_states_restore_to_the_measured_quality(first):
    header, lines = states.read_heaps_file(str(first / states.HEAPS_FILE))
    after_header, afters = states.read_after_states(str(first / states.AFTER_STATES_FILE))
    config = StudyConfig.from_dict(header['config'])
    assert after_header['policies'] == POLICIES and sorted(afters) == [0, 1]
    df = rows(first).set_index(['heap_id', 'policy'])
    world = StudyWorld(config)
    try:
        checked = 0
        for h, after in afters.items():
            scenario = Scenario.from_dict(lines[h]['scenario'])
            for policy in POLICIES:
                row = df.loc[(h, policy)]
                assert (after[policy] is None) == (not row['executed'])
                if after[policy] is None:
                    continue
                state = states.expand_after(scenario.state, after[policy])
                assert len(state.objects) == row['n_objects_after']
                world.cell.restore(state)
                q = evaluate_state_quality(world.cell, config, scenario.quality_key)
                assert q.overall == row['q_overall_after']
                assert q.parallel_jaw == row['q_parallel_jaw_after']
                checked += 1
        assert checked >= 3
    finally:
        world.close()


@pytest.mark.slow_physics
def test_compact_after_round_trips_and_refuses_unknown_objects(first):
    _, lines = states.read_heaps_file(str(first / states.HEAPS_FILE))
    before = Scenario.from_dict(lines[0]['scenario']).state
    from dataclasses import replace
    objects = list(before.objects)
    first_id = objects[0].id
    shift = np.array([0.01, 0, 0, 0, 0, 0, 0])
    # the first object moved, the order changed, nothing else moved
    shifted = replace(before, objects=objects[1:] + [
        replace(objects[0], pose=np.asarray(objects[0].pose) + shift)])
    compact = states.compact_after(before, shifted)
    assert list(compact['moved']) == [str(first_id)]
    assert compact['ids'] == sorted(o.id for o in before.objects)
    back = states.expand_after(before, compact)
    assert [o.id for o in back.objects] == compact['ids']
    for o in back.objects:
        want = next(s for s in shifted.objects if s.id == o.id)
        assert list(map(float, o.pose)) == list(map(float, want.pose))
    with pytest.raises(ValueError, match='after-state objects'):
        states.expand_after(before, {'ids': [99], 'moved': {}})


@pytest.mark.slow_physics
def test_sensitivity_reproduces_the_study_under_its_own_setting(first):
    study_cfg = StudyConfig.from_dict(
        states.read_heaps_file(str(first / states.HEAPS_FILE))[0]['config'])
    from grasp_quality.grippers import Uncertainty
    own = sensitivity.setting_config(study_cfg, Uncertainty().object_translation, 16)
    wide = sensitivity.setting_config(study_cfg, 0.005, 16)
    assert wide.quality_uncertainty[2] == 0.005
    assert wide.quality_uncertainty[:2] == own.quality_uncertainty[:2]
    df, _ = sensitivity.rescore_study(str(first), {'own': own, 'wide': wide}, progress=False)
    assert len(df) == 2 * 2 * len(POLICIES)
    mine = df[df['setting'] == 'own'].set_index(['heap_id', 'policy']).sort_index()
    theirs = rows(first).set_index(['heap_id', 'policy']).sort_index()
    np.testing.assert_array_equal(mine['q_overall_before'], theirs['q_overall_before'])
    np.testing.assert_array_equal(mine['q_overall_after'], theirs['q_overall_after'])
    np.testing.assert_array_equal(mine['overall_gain'], theirs['overall_gain'])
    unexecuted = df[~df['executed']]
    assert (unexecuted['overall_gain'] == 0).all()


@pytest.mark.slow_physics
def test_sensitivity_command_writes_the_summary(first, tmp_path):
    assert sensitivity.main(['--study', str(first), '--out', str(tmp_path), '--translations',
                             '0.001', '--samples', '8', '--no-progress']) == 0
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert list(summary['settings']) == ['study', 'object_translation_1mm_samples_8']
    entry = summary['settings']['object_translation_1mm_samples_8']
    assert entry['quality_samples'] == 8 and entry['object_translation'] == 0.001
    assert sorted(entry['ranking']) == sorted(POLICIES)
    assert set(entry['policies']) == set(POLICIES)
    assert summary['conclusions']['settings'] == list(summary['settings'])
    config = json.loads((tmp_path / 'config.json').read_text())
    assert set(config['source']) == {'commit', 'dirty'}
    study = summary['settings']['study']
    df = rows(first)
    improvable = df.groupby('heap_id')['overall_gain'].max() > 0
    part = df[df['heap_id'].isin(improvable.index[improvable])]
    for p in POLICIES:
        assert study['policies'][p]['mean'] == pytest.approx(
            part[part['policy'] == p]['overall_gain'].mean())


def _hand_rows() -> pd.DataFrame:
    # setting s1: a = (0.2, 0.4, 0), b = (0.1, 0.1, 0), c = 0; heap 2 improvable by none
    # setting s2: a = (0.3, 0.3, 0), b = (0.4, 0.2, 0.1), c = (0, 0, 0.05)
    table = {'s1': {'quasi_random': [0.2, 0.4, 0.0], 'boundary_shear': [0.1, 0.1, 0.0],
                    'free_space': [0.0, 0.0, 0.0]},
             's2': {'quasi_random': [0.3, 0.3, 0.0], 'boundary_shear': [0.4, 0.2, 0.1],
                    'free_space': [0.0, 0.0, 0.05]}}
    out = []
    for setting, per in table.items():
        for policy, gains in per.items():
            for heap, g in enumerate(gains):
                out.append({'setting': setting, 'heap_id': heap, 'policy': policy,
                            'executed': True, 'q_overall_before': 0.1,
                            'q_overall_after': 0.1 + g, 'overall_gain': g,
                            'q_overall_noise': 0.1 + 0.05 * heap})
    return pd.DataFrame(out)


def test_summary_of_hand_made_settings():
    summary = sensitivity.summarize_settings(_hand_rows(), {'s1': {}, 's2': {}})
    s1, s2 = summary['settings']['s1'], summary['settings']['s2']
    assert s1['n_improvable'] == 2 and s2['n_improvable'] == 3
    assert s1['policies']['quasi_random'] == {'mean': pytest.approx(0.3),
                                              'sem': pytest.approx(0.1), 'n': 2}
    assert s1['policies']['boundary_shear']['mean'] == pytest.approx(0.1)
    assert s1['policies']['boundary_shear']['sem'] == pytest.approx(0.0)
    assert s1['ranking'] == ['quasi_random', 'boundary_shear', 'free_space']
    assert s2['policies']['quasi_random']['mean'] == pytest.approx(0.2)
    assert s2['policies']['boundary_shear']['mean'] == pytest.approx(0.7 / 3)
    assert s2['ranking'] == ['boundary_shear', 'quasi_random', 'free_space']
    # noise floor: before 0.1, noise 0.1, 0.15, 0.2 -> variances 0, 0.00125, 0.005
    assert s1['noise_floor']['pooled_sd'] == pytest.approx(np.sqrt(0.00625 / 3))
    c = summary['conclusions']
    assert c['order_holds_everywhere'] == ['quasi_random > free_space',
                                           'boundary_shear > free_space']
    assert c['reversed'] == ['quasi_random vs boundary_shear']
    assert c['top'] == {'s1': 'quasi_random', 's2': 'boundary_shear'}
    # two or three heaps carry no significant difference after Holm
    assert c['significant_everywhere'] == []


def test_the_paper_policies_are_accepted():
    names = ['quasi_random_paper', 'boundary_shear_paper', 'free_space_paper',
             'max_clearance_paper', 'cluster_diffusion_paper', 'finger_clearance',
             'quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
             'cluster_diffusion']
    args = cli.build_parser().parse_args(['--heaps', '1', '--seed', '0', '--out', 'x',
                                          '--policies', *names])
    assert cli.config_from_args(args).policies == tuple(names)


@pytest.mark.slow_physics
def test_sensitivity_refuses_a_heap_without_after_states(first):
    _, lines = states.read_heaps_file(str(first / states.HEAPS_FILE))
    _, afters = states.read_after_states(str(first / states.AFTER_STATES_FILE))
    incomplete = {p: v for p, v in afters[0].items() if p != 'free_space'}
    config = StudyConfig(policies=tuple(POLICIES))
    with pytest.raises(ValueError, match='after state of free_space'):
        sensitivity.rescore_heap(lines[0], incomplete, POLICIES, {'s': config}, None)
    # heaps computed before after states were saved are left out of the file
    old = [{'task': {'heap_id': 0, 'seed': 1}, 'ok': True}]
    path = states.write_after_states(str(first / '..'), old, config)
    try:
        assert states.read_after_states(path)[1] == {}
    finally:
        os.remove(path)
