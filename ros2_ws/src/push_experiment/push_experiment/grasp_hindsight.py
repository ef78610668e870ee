"""Grasping alone with hindsight: how much of a pile can the observed candidates clear?

    python -m push_experiment.grasp_hindsight --rounds 60 --seed 2426 --workers 2 --out DIR

:mod:`push_experiment.grasp_oracle` measures one or two states of each round; this
follows the oracle through the whole round. From the round's start, every state is
observed and its selected candidates executed from the state rebuilt
(:func:`grasp_oracle.run_state`, the same selection, seeds and rows; state k's seed key
is [round seed, k], camera frame k); then the oracle's grasp is executed for real: the
first success, in :func:`grasp_oracle.oracle_pick`'s order (model collision-free first,
then predicted quality), that the YuMi model plans from home to the place pose
(``SimCell.plan_grasp``, as the cycle's arm check and the real driver; a refused one is
passed over), with the execution seed of its trial and the heap settled after it
(:func:`grasp_oracle.after_grasp`). The round ends when the bin is empty or no executed
candidate succeeds (``stuck``).

What grasping alone could clear with this sampler, gripper and tilt limit if it ranked
its candidates perfectly: issue 26's ``pile_5`` declutter and completion targets against
their reachable part. Two biases, opposite: only ``--top`` + ``--random`` candidates per
object and gripper are executed (a round may stick where an unexecuted candidate would
have worked: a lower bound), and the oracle keeps its lucky draws (its grasp re-executed
with new seeds, ``oracle_repeat``, says how lucky: an upper bound).

Outputs in ``--out``: ``candidates.csv`` and ``states.csv`` (grasp_oracle's columns;
stages ``step_<k>``), ``rounds.csv`` (:data:`ROUND_COLUMNS`), ``summary.json``
(:func:`summarize`) and ``config.json``.
"""

import csv
import json
import os
import sys
import time

from push_experiment import grasp_oracle as go

ROUND_COLUMNS = ('round_id', 'seed', 'objects', 'picks', 'steps', 'end', 'arm_refused',
                 'ejected', 'error')


def hindsight_pick(cell, cands: list, rows: list) -> tuple:
    """(row index or None, successes passed over because the arm model refused them):
    the oracle's grasp among ``rows`` (successes in :func:`grasp_oracle.oracle_pick`'s
    order) that the YuMi model plans."""
    from yumi_motion.grasp_motion import DEFAULT_PLACE_POSE, GraspRefused
    order = sorted((j for j, r in enumerate(rows) if r['success']),
                   key=lambda j: (-rows[j]['model_free'], -rows[j]['predicted_quality'], j))
    by_key = {(c.object_id, c.kind): c for c in cands}
    refused = 0
    for j in order:
        r = rows[j]
        c, i = by_key[(r['cluster'], r['gripper'])], int(r['candidate'])
        try:
            cell.plan_grasp(c.kind, c.positions[i], c.frames[i], float(c.widths[i]),
                            place_pose=DEFAULT_PLACE_POSE)
        except GraspRefused:
            refused += 1
            continue
        return j, refused
    return None, refused


def run_round_task(task: dict, top: int, n_random: int, oracle_repeats: int) -> tuple:
    """One round followed with hindsight: (round row, state rows, candidate rows). An
    exception ends the round with its ``error`` (that state's candidates left out)."""
    from push_experiment import clutter_scenes
    from push_experiment.config import StudyConfig
    from push_experiment.runner import _process_world
    cell = _process_world(StudyConfig()).cell
    scene = clutter_scenes.generate_round(cell, task['scene'], task['round_id'],
                                          task['seed'], task['kind'], task['n'])
    n = len(scene.objects)
    ids = list(range(n))
    record = {'round_id': task['round_id'], 'seed': task['seed'], 'objects': n, 'picks': 0,
              'steps': 0, 'end': '', 'arm_refused': 0, 'ejected': 0, 'error': ''}
    states, rows = [], []
    for k in range(n + 1):
        if scene is None:
            record['end'] = 'bin clear'
            break
        stage = f'step_{k}'
        keep = {}
        try:
            state, found, _ = go.run_state(cell, scene, stage, k, ids, top, n_random,
                                           oracle_repeats, key_index=k, keep=keep)
        except Exception as err:  # noqa: B902 - recorded, the round ends
            record['error'] = f'{type(err).__name__}: {err}'
            break
        states.append(state)
        rows += found
        record['steps'] = k + 1
        j, refused = hindsight_pick(cell, keep['cands'], found)
        record['arm_refused'] += refused
        if j is None:
            record['end'] = 'stuck'
            break
        r = found[j]
        c = next(c for c in keep['cands']
                 if c.object_id == r['cluster'] and c.kind == r['gripper'])
        i = int(r['candidate'])
        before = len(scene.objects)
        scene, ids, out = go.after_grasp(cell, scene, ids, c.kind, c.positions[i],
                                         c.frames[i], c.widths[i],
                                         [*keep['key'], go.EXECUTE_STREAM, j])
        picked = not isinstance(out, Exception) and bool(out.success)
        record['picks'] += int(picked)
        left = 0 if scene is None else len(scene.objects)
        record['ejected'] += before - left - int(picked)
        if not picked:      # the rebuilt trial succeeded; its repeat here did not
            record['end'] = 'repeat failed'
            break
    else:
        record['end'] = 'steps'
    return record, states, rows


def _pool_call(args: tuple) -> tuple:
    return run_round_task(*args)


def _rate(k, n):
    return None if not n else round(k / n, 4)


def summarize(rounds: list, states: list, rows: list) -> dict:
    """summary.json from the rows: the rounds' ceilings (``declutter`` = picks / objects,
    ``completion`` = rounds cleared / rounds) and the states' oracle repeats."""
    good = [r for r in rounds if not r['error']]
    objects = sum(int(r['objects']) for r in good)
    picks = sum(int(r['picks']) for r in good)
    cleared = sum(int(r['picks']) == int(r['objects']) for r in good)
    ends = {}
    for r in good:
        ends[r['end']] = ends.get(r['end'], 0) + 1
    left = {}
    for r in good:
        k = int(r['objects']) - int(r['picks'])
        left[str(k)] = left.get(str(k), 0) + 1
    names = {(int(r['round_id'])) for r in good}
    st = [s for s in states if int(s['round_id']) in names and not s.get('error')]
    n = sum(int(s['oracle_repeats']) for s in st)
    k = sum(int(s['oracle_repeat_successes']) for s in st)
    return {'rounds': len(good), 'rounds_with_error': len(rounds) - len(good),
            'objects': objects, 'picks': picks,
            'declutter': _rate(picks, objects), 'completion': _rate(cleared, len(good)),
            'ends': dict(sorted(ends.items())), 'objects_left': dict(sorted(left.items())),
            'ejected': sum(int(r['ejected']) for r in good),
            'arm_refused_successes': sum(int(r['arm_refused']) for r in good),
            'states': len(st), 'candidates_executed': sum(int(s['executed']) for s in st),
            'oracle_repeat': {'executions': n, 'successes': k, 'success_rate': _rate(k, n)}}


def read_csv(path: str) -> list:
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def write_outputs(rounds: list, states: list, rows: list, out: str, run: dict,
                  complete: bool) -> dict:
    """The CSVs, summary.json (from the CSVs as written) and config.json; the summary."""
    os.makedirs(out, exist_ok=True)

    def step(r):
        return int(r['round_id']), int(str(r['stage']).split('_')[1])
    rounds = sorted(rounds, key=lambda r: int(r['round_id']))
    go._write_csv(os.path.join(out, 'candidates.csv'), sorted(rows, key=step), go.COLUMNS)
    go._write_csv(os.path.join(out, 'states.csv'), sorted(states, key=step),
                  go.STATE_COLUMNS)
    go._write_csv(os.path.join(out, 'rounds.csv'), rounds, ROUND_COLUMNS)
    summary = summarize(read_csv(os.path.join(out, 'rounds.csv')),
                        read_csv(os.path.join(out, 'states.csv')),
                        read_csv(os.path.join(out, 'candidates.csv')))
    for name, data in (('summary.json', summary),
                       ('config.json', {**run, 'complete': bool(complete)})):
        with open(os.path.join(out, name), 'w') as f:
            json.dump(data, f, indent=1)
            f.write('\n')
    return summary


def parse_args(argv: list):
    """The parsed arguments; ValueError naming the first bad one."""
    p = go.candidate_parser('python -m push_experiment.grasp_hindsight',
                            __doc__.splitlines()[0])
    args = p.parse_args(argv)
    go.check_candidate_args(args)
    return args


def main(argv=None) -> int:
    """Command line (see the module docstring); exit 2 on bad arguments."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parse_args(argv)
    except ValueError as err:
        print(f'grasp_hindsight: error: {err}', file=sys.stderr)
        return 2
    run = go.run_config('push_experiment.grasp_hindsight', argv, args, stage='step')
    jobs = [(t, args.top, args.random, args.oracle_repeats) for t in go.round_tasks(args)]
    rounds, states, rows = [], [], []
    start = time.perf_counter()
    for done, (record, s, r) in enumerate(go.run_jobs(_pool_call, jobs, args.workers), 1):
        rounds.append(record)
        states += s
        rows += r
        print(json.dumps({**{k: record[k] for k in ('round_id', 'objects', 'picks', 'end')},
                          'seconds': round(time.perf_counter() - start, 1)}),
              file=sys.stderr, flush=True)
        if done % 10 == 0:
            write_outputs(rounds, states, rows, args.out, run, False)
    run['wall_seconds'] = round(time.perf_counter() - start, 1)
    summary = write_outputs(rounds, states, rows, args.out, run, True)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
