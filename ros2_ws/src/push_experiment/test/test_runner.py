"""Task model of push_experiment: seeds, progress bar, per-heap files and resume checks."""

import io
import json

import numpy as np
from push_experiment import runner
from push_experiment.config import StudyConfig
from push_planner.registry import installed_policies
import pytest


def test_heap_seeds_come_from_seed_sequence_and_ignore_the_study_size():
    tasks = runner.heap_tasks(5, 42)
    assert [t.heap_id for t in tasks] == [0, 1, 2, 3, 4]
    children = np.random.SeedSequence(42).spawn(5)
    assert [t.seed for t in tasks] == [int(c.generate_state(1, dtype=np.uint32)[0])
                                       for c in children]
    assert runner.heap_tasks(3, 42) == tasks[:3]
    assert runner.heap_tasks(2, 42, first=3) == tasks[3:]
    assert len({t.seed for t in runner.heap_tasks(200, 0)}) == 200
    assert runner.heap_tasks(1, 43)[0].seed != tasks[0].seed


@pytest.mark.parametrize('bad', [-1, 1.5, True])
def test_heap_tasks_rejects_bad_counts(bad):
    with pytest.raises(ValueError, match='number of heaps'):
        runner.heap_tasks(bad, 0)


def test_run_tasks_rejects_bad_workers(tmp_path):
    with pytest.raises(ValueError, match='workers >= 1'):
        runner.run_tasks([], StudyConfig(), str(tmp_path), workers=0)


def test_progress_bar_text_and_eta():
    stream = io.StringIO()
    bar = runner.Progress(4, done=1, stream=stream, width=8)
    assert bar.text().startswith('[##      ] 1/4 heaps')
    assert 'ETA --:--:--' in bar.text()
    bar.start -= 60.0           # pretend one minute passed, then one heap finished
    bar.update()
    line = stream.getvalue().splitlines()[-1]
    assert line.startswith('[####    ] 2/4 heaps 1.0/min')
    assert 'ETA 0:02:00' in line


def test_heap_result_files_roundtrip_and_refuse_another_study(tmp_path):
    task = runner.heap_tasks(1, 7)[0]
    config = StudyConfig()
    result = {'task': task.to_dict(), 'ok': True, 'rows': [{'heap_id': 0, 'policy': 'a'}]}
    path = runner.write_heap_result(str(tmp_path), result, config.digest())
    assert path.endswith('heaps/heap_000000.json')
    assert json.loads(open(path).read())['config_digest'] == config.digest()
    assert runner.read_heap_result(str(tmp_path), task, config.digest()) == result
    other = StudyConfig(policies=('quasi_random',))
    with pytest.raises(ValueError, match='same study'):
        runner.read_heap_result(str(tmp_path), task, other.digest())
    missing = runner.heap_tasks(2, 7)[1]
    assert runner.read_heap_result(str(tmp_path), missing, config.digest()) is None


def test_rows_are_sorted_by_heap_and_policy_whatever_the_arrival_order():
    results = [{'ok': True, 'rows': [{'heap_id': 2, 'policy': 'b'}, {'heap_id': 2,
                                                                     'policy': 'a'}]},
               {'ok': False, 'rows': []},
               {'ok': True, 'rows': [{'heap_id': 0, 'policy': 'b'}]}]
    rows = runner.rows_from_results(results)
    assert [(r['heap_id'], r['policy']) for r in rows] == [(0, 'b'), (2, 'a'), (2, 'b')]


def test_config_validation_and_digest():
    assert StudyConfig().digest() == StudyConfig().digest()
    assert StudyConfig(input='cloud').digest() != StudyConfig().digest()
    with pytest.raises(ValueError, match='input'):
        StudyConfig(input='mesh')
    with pytest.raises(ValueError, match='distinct policies'):
        StudyConfig(policies=('quasi_random', 'quasi_random'))
    with pytest.raises(ValueError, match='n_objects_range'):
        StudyConfig(n_objects_range=(5, 2))
    assert StudyConfig.from_dict(StudyConfig().to_dict()) == StudyConfig()


def test_a_failing_heap_is_reported_not_raised():
    # Threshold 1: the first heap drawn is a scenario; then planning raises.
    config = StudyConfig(policies=('no_such_policy',), n_objects_range=(3, 3),
                         quality_threshold=1.0, grasps_per_object=10, quality_samples=8)
    result = runner.run_task(runner.heap_tasks(1, 3)[0].to_dict(), config.to_dict())
    assert result['ok'] is False and result['rows'] == []
    assert result['reason'] == ('error: ValueError: expected policy one of '
                                f"{installed_policies()}, got 'no_such_policy'")
    assert 'Traceback' in result['traceback']
    assert runner.rows_from_results([result]) == []
