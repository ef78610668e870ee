"""Small seeded push_experiment studies end to end (real sim, planner, grasp quality)."""

import io
import json
import os

import numpy as np
import pandas as pd
from push_experiment import analysis, cli, runner
from push_experiment.config import StudyConfig
from push_experiment.dataset import attempt_seed, generate_scenario, Scenario
from push_experiment.quality import evaluate_state_quality
from push_experiment.rollout import ROLLOUT_COLUMNS, StudyWorld
import pytest

POLICIES = ['quasi_random', 'boundary_shear', 'free_space']
SMALL = ['--policies', *POLICIES, '--n-objects', '4', '6', '--grasps-per-object', '30',
         '--quality-samples', '16', '--no-progress']
# plan_time_ms is wall-clock time, the only column allowed to differ between runs.
TIMED = ['plan_time_ms']


def study(out, *extra, heaps=3, seed=5) -> int:
    args = cli.build_parser().parse_args(
        ['--heaps', str(heaps), '--seed', str(seed), '--out', str(out), *SMALL, *extra])
    return cli.run(args, stdout=io.StringIO())


def rows(out) -> pd.DataFrame:
    return pd.read_csv(os.path.join(out, 'rollouts.csv')).drop(columns=TIMED)


@pytest.fixture(scope='module')
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp('serial')
    assert study(out, '--workers', '1') == 0
    return out


@pytest.mark.slow_physics
def test_outputs_exist_with_the_documented_columns(serial):
    df = pd.read_csv(serial / 'rollouts.csv')
    assert list(df.columns) == list(ROLLOUT_COLUMNS)
    assert len(df) == 3 * len(POLICIES)
    assert sorted(set(df['policy'])) == sorted(POLICIES)
    assert list(df[['heap_id', 'policy']].itertuples(index=False, name=None)) == sorted(
        df[['heap_id', 'policy']].itertuples(index=False, name=None))
    summary = pd.read_csv(serial / 'summary.csv')
    assert list(summary.columns) == list(analysis.SUMMARY_COLUMNS + analysis.CI_COLUMNS)
    assert set(summary['metric']) == set(analysis.METRICS)
    assert set(summary['subset']) <= {'all', 'improvable'}
    stats = json.loads((serial / 'stats.json').read_text())
    assert set(stats['anova']['all']) == set(analysis.METRICS)
    assert set(stats['regression']['all']['overall_gain']['coefficients']) == {
        'boundary_shear', 'free_space'}
    for name in ('fig2_metrics.png', 'fig3_grippers.png'):
        assert (serial / name).read_bytes()[:4] == b'\x89PNG'
    images = sorted(os.listdir(serial / 'images'))
    assert len(images) == 2 * len(POLICIES)
    assert all(n.endswith('.png') for n in images)
    config = json.loads((serial / 'config.json').read_text())
    assert config['config']['policies'] == POLICIES


@pytest.mark.slow_physics
def test_metrics_lie_in_their_ranges_and_match_the_qualities(serial):
    df = pd.read_csv(serial / 'rollouts.csv')
    for metric in analysis.METRICS:
        assert df[metric].between(-1.0, 1.0).all(), metric
    for grip in ('parallel_jaw', 'suction', 'overall'):
        before, after = df[f'q_{grip}_before'], df[f'q_{grip}_after']
        assert before.between(0, 1).all() and after.between(0, 1).all()
        np.testing.assert_allclose(df[f'{grip}_gain'], after - before, atol=1e-12)
    np.testing.assert_allclose(df['q_overall_before'],
                               np.maximum(df['q_parallel_jaw_before'], df['q_suction_before']))
    # Algorithm 1 saves heaps below the threshold unless it stopped on failures.
    below = df[df['stop_reason'] == 'quality']
    assert (below['q_overall_before'] < StudyConfig().quality_threshold).all()
    assert df['n_objects'].min() >= StudyConfig().min_objects
    unchanged = df[~df['executed']]
    assert (unchanged[list(analysis.METRICS)] == 0).all().all()
    moved = df[df['executed']]
    assert len(moved) > 0 and moved[['push_start_x', 'push_end_x']].notna().all().all()
    np.testing.assert_allclose(moved['push_start_z'], moved['push_end_z'])


@pytest.mark.slow_physics
def test_workers_2_gives_the_rows_of_workers_1(serial, tmp_path):
    assert study(tmp_path, '--workers', '2', '--no-images') == 0
    pd.testing.assert_frame_equal(rows(tmp_path), rows(serial))


@pytest.mark.slow_physics
def test_same_seed_same_rows_in_one_process_whatever_ran_before(serial):
    config = cli.config_from_args(cli.build_parser().parse_args(
        ['--heaps', '3', '--seed', '5', '--out', 'unused', *SMALL]))
    # The serial study ran heaps 0, 1, 2 in this process; now another heap, then heap 2.
    runner.run_task(runner.heap_tasks(1, 99)[0].to_dict(), config.to_dict())
    again = runner.run_task(runner.heap_tasks(3, 5)[2].to_dict(), config.to_dict())
    strip = pd.DataFrame([{k: v for k, v in r.items() if k not in TIMED}
                          for r in again['rows']])
    on_disk = rows(serial)
    on_disk = on_disk[on_disk['heap_id'] == 2].reset_index(drop=True)
    pd.testing.assert_frame_equal(strip[list(on_disk.columns)].sort_values('policy')
                                  .reset_index(drop=True), on_disk, check_dtype=False)
    states = [json.loads((serial / 'heaps' / f'heap_00000{i}.json').read_text())[
        'scenario']['state'] for i in range(3)]
    # Three different heaps: pairwise different states (a != b != c never compares a, c).
    assert all(states[i] != states[j] for i in range(3) for j in range(i + 1, 3))


@pytest.mark.slow_physics
def test_restoring_a_saved_heap_gives_the_same_state_and_quality(serial):
    data = json.loads((serial / 'heaps' / 'heap_000001.json').read_text())
    scenario = Scenario.from_dict(data['scenario'])
    config = StudyConfig.from_dict(json.loads((serial / 'config.json').read_text())['config'])
    world = StudyWorld(config)
    try:
        world.cell.load_heap(123, 5)             # something else first
        world.cell.restore(scenario.state)
        state = world.cell.state()
        assert [o.id for o in state.objects] == [o.id for o in scenario.state.objects]
        for got, want in zip(state.objects, scenario.state.objects):
            assert got.spec == want.spec
            np.testing.assert_allclose(got.pose, want.pose, atol=1e-9)
        assert state.friction == scenario.state.friction
        # Algorithm 1's last evaluation of this heap, with the same key, on the restore.
        key = [attempt_seed(scenario.seed, scenario.attempt), scenario.grasps]
        assert scenario.quality_key == key
        assert evaluate_state_quality(world.cell, config, key) == scenario.quality
        before = pd.read_csv(serial / 'rollouts.csv').query('heap_id == 1')
        assert (before['q_overall_before'] == scenario.quality.overall).all()
    finally:
        world.close()


@pytest.mark.slow_physics
def test_resume_skips_finished_heaps_and_redoes_missing_ones(serial, tmp_path):
    out = tmp_path / 'resumed'
    os.makedirs(out / 'heaps')
    for name in ('heap_000000.json', 'heap_000002.json'):
        (out / 'heaps' / name).write_bytes((serial / 'heaps' / name).read_bytes())
    stamp = os.path.getmtime(out / 'heaps' / 'heap_000000.json')
    assert study(out, '--workers', '1', '--resume', '--no-images') == 0
    assert os.path.getmtime(out / 'heaps' / 'heap_000000.json') == stamp
    pd.testing.assert_frame_equal(rows(out), rows(serial))
    with pytest.raises(ValueError, match='same study'):
        study(out, '--workers', '1', '--resume', '--no-images', '--push-length', '0.08')


@pytest.mark.slow_physics
def test_analyse_only_rebuilds_the_outputs_and_keeps_the_run_record(serial, tmp_path):
    out = tmp_path / 'analysed'
    os.makedirs(out / 'heaps')
    for name in os.listdir(serial / 'heaps'):
        (out / 'heaps' / name).write_bytes((serial / 'heaps' / name).read_bytes())
    record = {'command': 'push_experiment (the run that made the heaps)'}
    (out / 'config.json').write_text(json.dumps(record))
    assert study(out, '--analyse-only', '--no-images') == 0
    assert json.loads((out / 'config.json').read_text()) == record
    pd.testing.assert_frame_equal(rows(out), rows(serial))
    pd.testing.assert_frame_equal(pd.read_csv(out / 'summary.csv'),
                                  pd.read_csv(serial / 'summary.csv'))


@pytest.mark.slow_physics
def test_cloud_input_plans_on_segmented_objects(tmp_path):
    assert study(tmp_path, '--workers', '1', '--input', 'cloud', '--no-images',
                 heaps=1) == 0
    df = pd.read_csv(tmp_path / 'rollouts.csv')
    assert (df['input'] == 'cloud').all()
    assert (df['n_segmented'] >= 1).all()
    assert df['planned'].any()


def test_unknown_policy_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match='unknown'):
        study(tmp_path, '--policies', 'teleport')


@pytest.mark.slow_physics
@pytest.mark.skipif(not runner.ray_available(), reason='ray is not importable')
def test_ray_local_gives_the_rows_of_workers_1(serial, tmp_path):
    assert study(tmp_path, '--ray', 'local', '--workers', '2', '--no-images', heaps=2) == 0
    want = rows(serial)
    pd.testing.assert_frame_equal(rows(tmp_path), want[want['heap_id'] < 2])


def test_an_object_the_sim_cannot_build_discards_only_that_attempt(monkeypatch):
    config = StudyConfig(n_objects_range=(3, 3), quality_threshold=1.0,
                         grasps_per_object=10, quality_samples=8)
    world = StudyWorld(config)
    real, calls = world.cell.load_heap, []

    def first_fails(seed, n_objects):
        calls.append(seed)
        if len(calls) == 1:
            raise ValueError('No points given')
        return real(seed, n_objects)

    monkeypatch.setattr(world.cell, 'load_heap', first_fails)
    try:
        scenario, attempts = generate_scenario(0, 7, config, world.cell)
    finally:
        world.close()
    assert attempts[0]['stop_reason'] == 'load error: No points given'
    assert scenario is not None and scenario.attempt == 1 and len(calls) == 2
