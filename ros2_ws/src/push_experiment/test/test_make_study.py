"""make study: the clean-checkout refusal, the stages' commands, the provenance check."""

import json
import os
import subprocess

from push_experiment import cli, make_study
from push_experiment.config import registered_policies
import pytest


def _repo(tmp_path):
    root = tmp_path / 'repo'
    (root / 'docs' / 'results').mkdir(parents=True)
    (root / 'src.py').write_text('x = 1\n')
    (root / 'docs' / 'results' / 'a.json').write_text('{}\n')
    env = {**os.environ, 'GIT_AUTHOR_NAME': 't', 'GIT_AUTHOR_EMAIL': 't@t',
           'GIT_COMMITTER_NAME': 't', 'GIT_COMMITTER_EMAIL': 't@t'}
    for cmd in (['init', '-q'], ['add', '.'], ['commit', '-qm', 'init']):
        subprocess.run(['git', *cmd], cwd=root, check=True, env=env)
    return root


def test_a_clean_checkout_gives_its_commit_and_a_dirty_one_is_refused(tmp_path):
    root = _repo(tmp_path)
    head = make_study.git(str(root), 'rev-parse', 'HEAD').strip()
    assert make_study.check_clean(str(root)) == head
    (root / 'src.py').write_text('x = 2\n')
    with pytest.raises(RuntimeError, match=r'refusing to run(.|\n)*src\.py'):
        make_study.check_clean(str(root))
    (root / 'src.py').write_text('x = 1\n')
    (root / 'new.py').write_text('')                       # untracked counts too
    with pytest.raises(RuntimeError, match='new.py'):
        make_study.check_clean(str(root))
    os.remove(root / 'new.py')
    (root / 'docs' / 'results' / 'a.json').write_text('{"changed": 1}\n')
    with pytest.raises(RuntimeError, match='a.json'):
        make_study.check_clean(str(root))
    # a resumed run may find its own results changed, never the source
    assert make_study.check_clean(str(root), allow_results=True) == head
    assert make_study.main(['--root', str(root), '--dry-run']) == 2


def test_the_command_line_refuses_a_dirty_checkout(tmp_path, capsys):
    root = _repo(tmp_path)
    (root / 'src.py').write_text('x = 3\n')
    assert make_study.main(['--root', str(root), '--stages', 'sensitivity']) == 2
    assert 'refusing to run' in capsys.readouterr().err


def test_a_dry_run_on_a_clean_checkout_prints_every_command(tmp_path, capsys):
    root = _repo(tmp_path)
    assert make_study.main(['--root', str(root), '--dry-run', '--workers', '3']) == 0
    out = capsys.readouterr().out
    for stage in make_study.STAGES:
        assert f'== {stage.name}' in out
    assert '--workers 3' in out and '{workers}' not in out
    assert not (root / make_study.RECORD).exists()


def test_every_study_command_is_valid_and_writes_under_docs_results():
    known = set(registered_policies())
    assert set(make_study.MAIN_POLICIES) <= known and len(make_study.MAIN_POLICIES) == 11
    names = make_study.stage_names()
    assert len(names) == len(set(names))
    for stage in make_study.STAGES:
        assert all(o.startswith('docs/results/') for o in stage.outputs), stage.name
        assert set(stage.studies) <= set(stage.outputs)
        for command in stage.commands:
            assert command[0] == make_study.PY
            out = command[command.index('--out') + 1]
            assert any(out == o or out.startswith(o + '/') for o in stage.outputs), out
            if command[1:3] == ['-m', 'push_experiment.cli']:
                args = cli.build_parser().parse_args(make_study.expand(command, 2)[3:])
                cli.config_from_args(args)             # every policy is installed
                assert args.heaps >= 60 and args.out in stage.studies
    main = make_study.STAGES[0]
    args = cli.build_parser().parse_args(make_study.expand(main.commands[0], 2)[3:])
    assert main.name == 'study_s2018' and args.heaps >= 1000
    assert tuple(args.policies) == make_study.MAIN_POLICIES


def test_provenance_is_checked(tmp_path):
    folder = tmp_path / 'docs' / 'results' / 'x'
    folder.mkdir(parents=True)
    with pytest.raises(RuntimeError, match='config.json'):
        make_study.check_provenance(str(tmp_path), 'docs/results/x', 'abc')
    make_study.write_stamp(str(tmp_path), 'docs/results/x', 'abc', [['python', 'x.py']])
    make_study.check_provenance(str(tmp_path), 'docs/results/x', 'abc')
    data = json.loads((folder / 'config.json').read_text())
    assert data['source'] == {'commit': 'abc', 'dirty': False}
    with pytest.raises(RuntimeError, match='record commit def'):
        make_study.check_provenance(str(tmp_path), 'docs/results/x', 'def')
    (folder / 'config.json').write_text(json.dumps({'source': {'commit': 'abc',
                                                               'dirty': True}}))
    with pytest.raises(RuntimeError, match='dirty false'):
        make_study.check_provenance(str(tmp_path), 'docs/results/x', 'abc')


def test_source_version_ignores_results_but_not_source():
    source = cli.source_version()
    assert len(source['commit']) == 40 and isinstance(source['dirty'], bool)
    assert cli.RESULTS_PATHSPEC.endswith('docs/results')


def test_a_stage_replaces_its_outputs_and_stamps_them(tmp_path):
    root = _repo(tmp_path)
    old = root / 'docs' / 'results' / 't'
    old.mkdir()
    (old / 'stale.txt').write_text('from an older run')
    script = ('import os; os.makedirs("docs/results/t", exist_ok=True); '
              'open("docs/results/t/out.txt", "w").write("new")')
    stage = make_study.Stage('t', ('docs/results/t',),
                             [[make_study.PY, '-c', script, '--out', 'docs/results/t']],
                             stamp=('docs/results/t',))
    entry = make_study.run_stage(str(root), stage, 'c0ffee', 1, False, False, False,
                                 open(os.devnull, 'w'))
    assert entry['status'] == 'done' and entry['outputs'] == ['docs/results/t']
    assert sorted(os.listdir(old)) == ['config.json', 'out.txt']
    make_study.check_provenance(str(root), 'docs/results/t', 'c0ffee')
    failing = make_study.Stage('f', ('docs/results/f',),
                               [[make_study.PY, '-c', 'raise SystemExit(3)', '--out',
                                 'docs/results/f']])
    with pytest.raises(subprocess.CalledProcessError):
        make_study.run_stage(str(root), failing, 'c0ffee', 1, False, False, False,
                             open(os.devnull, 'w'))


def test_resume_and_committed_heaps_reach_the_study_commands(tmp_path):
    stage = next(s for s in make_study.STAGES if s.name == 'study_s2018_cloud')
    (tmp_path / stage.studies[0]).mkdir(parents=True)
    (tmp_path / stage.studies[0] / 'heaps.jsonl.gz').write_bytes(b'')
    commands, saved = make_study.prepare_commands(str(tmp_path), stage, 2, False, False)
    assert saved == {} and all('--resume' not in c for c in commands)
    commands, saved = make_study.prepare_commands(str(tmp_path), stage, 2, True, True)
    assert all(c[-1] == '--resume' for c in commands)
    assert saved == {stage.studies[0]: str(tmp_path / stage.studies[0] / 'heaps.jsonl.gz')}
    compare = next(s for s in make_study.STAGES if s.name == 'compare_finger_clearance')
    commands, _ = make_study.prepare_commands(str(tmp_path), compare, 2, True, True)
    assert '--resume' not in commands[0]


def test_a_stage_keeps_the_hand_written_files_of_its_folders(tmp_path):
    root = _repo(tmp_path)
    folder = root / 'docs' / 'results' / 'k'
    folder.mkdir()
    (folder / 'PLAN.md').write_text('the pre-registration')
    (folder / 'README.md').write_text('what the result means')
    (folder / 'rows.csv').write_text('from an older run')
    script = 'open("docs/results/k/rows.csv", "w").write("new")'
    stage = make_study.Stage('k', ('docs/results/k',),
                             [[make_study.PY, '-c', script, '--out', 'docs/results/k']],
                             stamp=('docs/results/k',))
    make_study.run_stage(str(root), stage, 'c0ffee', 1, False, False, False,
                         open(os.devnull, 'w'))
    assert sorted(os.listdir(folder)) == ['PLAN.md', 'README.md', 'config.json', 'rows.csv']
    assert (folder / 'PLAN.md').read_text() == 'the pre-registration'
    assert (folder / 'README.md').read_text() == 'what the result means'
    assert (folder / 'rows.csv').read_text() == 'new'


def test_resume_reaches_the_held_out_lookahead_and_not_the_others(tmp_path):
    heldout = next(s for s in make_study.STAGES if s.name == 'lookahead_heldout')
    commands, _ = make_study.prepare_commands(str(tmp_path), heldout, 2, True, False)
    assert commands[0][-1] == '--resume'
    commands, _ = make_study.prepare_commands(str(tmp_path), heldout, 2, False, False)
    assert '--resume' not in commands[0]
    for name in ('sensitivity', 'grasp_calibration', 'cell_cycle', 'quality_noise'):
        stage = next(s for s in make_study.STAGES if s.name == name)
        commands, _ = make_study.prepare_commands(str(tmp_path), stage, 2, True, False)
        assert all('--resume' not in c for c in commands), name


def test_resume_runs_a_stage_not_started_fresh_and_keeps_other_processes_entries(
        tmp_path, monkeypatch):
    root = _repo(tmp_path)
    head = make_study.git(str(root), 'rev-parse', 'HEAD').strip()

    def stage(name):
        script = (f'import os; os.makedirs("docs/results/{name}", exist_ok=True); '
                  f'open("docs/results/{name}/out.txt", "w").write("new")')
        return make_study.Stage(name, (f'docs/results/{name}',),
                                [[make_study.PY, '-c', script, '--out', f'docs/results/{name}']],
                                stamp=(f'docs/results/{name}',))

    monkeypatch.setattr(make_study, 'STAGES', [stage('a'), stage('b'), stage('c')])
    for name in 'bc':
        (root / 'docs' / 'results' / name).mkdir()
        (root / 'docs' / 'results' / name / 'stale.txt').write_text('an older run')
    record = {'commit': head, 'dirty': False, 'stages': {
        'a': {'status': 'done'},                        # skipped
        'c': {'status': 'started'}}}                    # interrupted: outputs kept
    (root / make_study.RECORD).write_text(json.dumps(record))
    assert make_study.main(['--root', str(root), '--resume', '--stages', 'b', 'c']) == 0
    assert sorted(os.listdir(root / 'docs' / 'results' / 'b')) == ['config.json', 'out.txt']
    assert 'stale.txt' in os.listdir(root / 'docs' / 'results' / 'c')
    saved = json.loads((root / make_study.RECORD).read_text())
    assert [saved['stages'][n]['status'] for n in 'abc'] == ['done', 'done', 'done']


def test_a_process_saves_only_its_own_stage_into_the_record(tmp_path):
    root = _repo(tmp_path)
    on_disk = {'commit': 'c0ffee', 'stages': {'x': {'status': 'done'}}}
    (root / make_study.RECORD).write_text(json.dumps(on_disk))
    mine = {'commit': 'c0ffee', 'stages': {'y': {'status': 'started'}}}
    make_study._save_record(str(root), mine, 'y')
    saved = json.loads((root / make_study.RECORD).read_text())
    assert saved['stages'] == {'x': {'status': 'done'}, 'y': {'status': 'started'}}
    other = {'commit': 'beef', 'stages': {'z': {'status': 'done'}}}
    make_study._save_record(str(root), other, 'z')       # another commit: replaced
    assert json.loads((root / make_study.RECORD).read_text())['stages'] == {
        'z': {'status': 'done'}}


#: Stages whose committed outputs are not yet those of the record's run. ``make study``
#: is being run stage by stage at one commit over several sessions (push_experiment
#: README, "Duration and where the committed results stand"); the outputs of these
#: stages are still the older files their config.json name. Empty once every committed
#: result is one make-study run; a stage leaves this list in the commit that adds its
#: regenerated outputs.
#: grasp_calibration_points: the points model's fit and its pre-registered held-out run,
#: made at b910dc7 outside a make-study run (its config.json); the next make study records
#: it.
#: grasp_calibration_points2: issue 24's second pass, made stage by stage outside a
#: make-study run (its config.json); the diagnostic CSVs describe the model before it.
#: clutter_removal: issue 26's benchmark, made outside a make-study run (its config.json).
#: grasp_calibration_points3, observed_seal_strain: the seal strain fix, made outside a
#: make-study run (their config.json).
#: grasp_oracle_pile5: issue 26's grasp ceiling on pile_5, made outside a make-study run
#: (its config.json). grasp_calibration_points6 and 7, grasp_miss_diagnosis: the approach-path
#: and floor checks, made outside a make-study run (their config.json); points8, points9,
#: points10 and demo_ceiling: the jaw hold refit, the raised jaw grasps, the wider suction
#: cone, the demo's ceiling, likewise.
PENDING = ('grasp_calibration_points', 'grasp_calibration_points2', 'segmentation',
           'clutter_removal', 'grasp_calibration_points3', 'observed_seal_strain',
           'grasp_calibration_points4', 'grasp_calibration_points5', 'grasp_oracle_pile5',
           'grasp_miss_diagnosis', 'grasp_calibration_points6', 'grasp_calibration_points7',
           'grasp_calibration_points8', 'grasp_calibration_points9', 'demo_ceiling',
           'retry_memory', 'tilt_cone', 'grasp_calibration_points10',
           'grasp_calibration_points11', 'grasp_calibration_points12',
           'grasp_calibration_points13')


#: Outputs kept from a pre-registered run, which is run once (its PLAN.md): the folder stays
#: that run's, made at the commit given here, and ``make study``'s regeneration of it at
#: the record's commit is committed beside it in ``regenerated_<commit>/`` rather than
#: over it (docs/results/lookahead_heldout/README.md).
REGISTERED = {'docs/results/lookahead_heldout': '4fb75e98a1d5b019a233224ae74c5c914ce74040'}


def _tracked_root():
    here = os.path.dirname(os.path.realpath(__file__))
    try:
        root = make_study.git(here, 'rev-parse', '--show-toplevel').strip()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip('not a git checkout: the committed results cannot be checked')
    if not os.path.isfile(os.path.join(root, make_study.RECORD)):
        pytest.skip(f'no {make_study.RECORD} in {root}')
    return root


def test_the_committed_results_are_one_make_study_run():
    """docs/results/make_study.json is one run at one clean commit of today's STAGES.

    Every stage but :data:`PENDING` is recorded done with the commands STAGES gives
    today (``--resume`` aside), each of its outputs exists and every output folder's
    config.json records the run's commit, clean; every top-level entry of docs/results
    is some stage's output; the commit is HEAD's ancestor (when history is there).
    """
    root = _tracked_root()
    with open(os.path.join(root, make_study.RECORD)) as f:
        record = json.load(f)
    commit, stages = record['commit'], record['stages']
    assert len(commit) == 40 and record['dirty'] is False
    done = {name for name, entry in stages.items() if entry.get('status') == 'done'}
    assert set(make_study.stage_names()) - done == set(PENDING), (
        "a stage is done at the record's commit but still listed PENDING, or pending and "
        'not listed')
    outputs = {make_study.RECORD, f'{make_study.RESULTS}/.gitignore'}
    for stage in make_study.STAGES:
        outputs.update(stage.outputs)
        if stage.name not in done:
            continue
        entry = stages[stage.name]
        want = [make_study.shown(make_study.expand(c, record['workers']))
                for c in stage.commands]
        got = [c.removesuffix(' --resume') for c in entry['commands']]
        assert got == want, stage.name
        assert entry['outputs'] == list(stage.outputs) and entry['seconds'] > 0
        for out in stage.outputs:
            path = os.path.join(root, out)
            assert os.path.exists(path), out
            if out in REGISTERED:
                make_study.check_provenance(root, out, REGISTERED[out])
                make_study.check_provenance(root, f'{out}/regenerated_{commit[:7]}', commit)
            elif os.path.isdir(path):
                make_study.check_provenance(root, out, commit)
    tracked = make_study.git(root, 'ls-files', make_study.RESULTS).split()
    top = {'/'.join(p.split('/')[:3]) for p in tracked}
    assert top <= outputs, f'committed results no stage writes: {sorted(top - outputs)}'
    shallow = make_study.git(root, 'rev-parse', '--is-shallow-repository').strip()
    if shallow == 'false':
        ancestor = subprocess.run(['git', 'merge-base', '--is-ancestor', commit, 'HEAD'],
                                  cwd=root)
        assert ancestor.returncode == 0, f'the study commit {commit} is not an ancestor of HEAD'


def test_no_committed_anova_is_one_the_no_residual_variance_guard_decides():
    """analysis.rm_anova's guard (F undefined without residual variance) came after the
    study commit: it cannot have changed a committed stats.json, since every committed
    F is positive and far from the 1/1e-31 of zero residuals, or undefined for a single
    policy or too few heaps."""
    root = _tracked_root()
    files = make_study.git(root, 'ls-files', f'{make_study.RESULTS}/*stats.json').split()
    assert files
    for name in files:
        with open(os.path.join(root, name)) as f:
            anova = json.load(f)['anova']
        for subset in anova.values():
            for result in subset.values():
                if result['F'] is None:
                    assert result['n_policies'] < 2 or result['n_heaps'] < 2, name
                else:
                    assert 0 < result['F'] < 1e12 and result['p'] is not None, name
