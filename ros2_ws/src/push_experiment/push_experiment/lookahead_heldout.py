"""sim_lookahead in a world it does not share: the pre-registered held-out study.

Plan: ``docs/results/lookahead_heldout/PLAN.md``. Per heap (Algorithm 1,
``dataset.generate_scenario``, run in a :class:`~push_experiment.heldout_world.HeldoutCell`
whose objects have their own friction, mass and restitution) and per input (``cloud``:
the rendered, segmented cloud; ``state``: ground-truth meshes), four arms are executed
on the simulated YuMi of that world and measured with the study's ground-truth metrics
(``quality.push_metrics``, the heap's common-random-number key):

- ``boundary_shear``: the study's own rollout (``rollout.rollout_policy``);
- ``sim_lookahead``: its candidate pool (``push_lookahead.policies.sim_lookahead_candidates``
  with the generator the study gives sim_lookahead) scored by its forward model
  (``sim_lookahead_scores``), its choice (``best_index``) executed; this is exactly the
  registered policy's computation, split so the pool can be reused;
- ``random_candidate``: a uniformly random member of that same pool (seeded per heap
  and input, independently of the pool);
- ``oracle``: every candidate of the pool executed, the best overall gain taken.

A push that is not planned or that the arm refuses leaves the heap unchanged (gain 0),
as in the study; an empty pool gives gain 0 to the three pool arms.

``python -m push_experiment.lookahead_heldout --heaps 400 --seed S --input cloud state
--out DIR [--workers 2] [--resume]`` writes ``DIR/heaps/heap_NNNNNN.json`` (one per heap,
for resuming an interrupted run), ``DIR/rows.csv`` (one row per heap and input),
``DIR/candidates.csv`` (one row per executed candidate), ``DIR/summary.json``
(:func:`summarize`) and ``DIR/config.json``. ``--summarize-only`` recomputes the
summary from ``DIR/rows.csv``.
"""

import argparse
import csv
from dataclasses import asdict
import json
import math
import multiprocessing
import os
import sys
import time
import traceback
import zlib

import numpy as np
from push_experiment.config import StudyConfig
from push_experiment.heldout_world import HeldoutDynamics, HeldoutStudyWorld
from push_experiment.rollout import planner_config, planning_scene_of, policy_key, \
    rollout_policy

POLICY, BASELINE = 'sim_lookahead', 'boundary_shear'
ARMS = ('sim_lookahead', 'boundary_shear', 'random_candidate', 'oracle')
INPUTS = ('cloud', 'state')
BOOTSTRAP_RESAMPLES = 10_000
ALPHA = 0.05
#: Seed words of the random-candidate choice and of the bootstrap.
RANDOM_KEY = zlib.crc32(b'random_candidate')
BOOTSTRAP_KEY = zlib.crc32(b'lookahead_heldout_bootstrap')

ROW_COLUMNS = (
    'heap_id', 'seed', 'input', 'n_objects', 'n_segmented', 'n_candidates',
    'q_overall_before', 'gain_sim_lookahead', 'gain_boundary_shear',
    'gain_random_candidate', 'gain_oracle', 'sim_lookahead_index', 'random_index',
    'oracle_index', 'boundary_shear_index', 'sim_lookahead_predicted',
    'plan_ms_sim_lookahead', 'plan_ms_boundary_shear', 'executed_boundary_shear',
    'message', 'seconds')
CANDIDATE_COLUMNS = (
    'heap_id', 'input', 'index', 'source', 'predicted', 'overall_gain', 'executed',
    'push_start_x', 'push_start_y', 'push_end_x', 'push_end_y', 'push_z', 'message')


def study_config(input_: str, tiny: bool = False) -> StudyConfig:
    """The study's settings for one input; ``tiny``: small heaps and quality (tests)."""
    extra = ({'n_objects_range': (4, 5), 'grasps_per_object': 20, 'quality_samples': 8}
             if tiny else {})
    return StudyConfig(policies=(POLICY, BASELINE), input=input_, **extra)


def execute_measured(cell, scenario, push, config: StudyConfig, before_objects) -> dict:
    """Restore the heap, execute ``push`` on the YuMi, measure it as ``rollout_policy`` does.

    Returns
    -------
    dict
        ``executed``, ``message`` and the four gains of ``quality.push_metrics``
        (all 0 when the arm refused the push: the heap did not change).
    """
    from push_experiment.rollout import measure_after
    cell.restore(scenario.state)
    outcome = cell.execute_push(push.start, push.end)
    _, _, gains = measure_after(cell, scenario, config, before_objects,
                                bool(outcome.success))
    return {'executed': bool(outcome.success), 'message': str(outcome.message), **gains}


def pool_and_choice(scene, config: StudyConfig, seed: int) -> tuple:
    """sim_lookahead's pool, its scores and its choice on ``scene`` (None: no scene).

    Returns
    -------
    plans : list of PushPlan
    scores : list of float, or None when the forward model could not load the scene
    index : int
        sim_lookahead's choice (-1: it plans nothing).
    ms : float
        Planning time of the pool and the scores, milliseconds.
    """
    from push_lookahead.policies import best_index, sim_lookahead_candidates, \
        sim_lookahead_scores
    from push_planner.candidates import PlanContext
    if scene is None:
        return [], None, -1, 0.0
    start = time.perf_counter()
    context = PlanContext(scene, planner_config(config, 0))
    rng = np.random.default_rng([int(seed), policy_key(POLICY)])
    plans = sim_lookahead_candidates(context, rng)
    scores, index = None, -1
    if plans:
        try:
            scores = sim_lookahead_scores(scene, context.config.pusher, plans)
            index = best_index(scores)
        except ValueError:
            scores = None
    return plans, scores, index, (time.perf_counter() - start) * 1e3


def random_index(n: int, seed: int, input_: str) -> int:
    """The random-candidate control's pick among ``n`` candidates (-1 when n == 0)."""
    if n == 0:
        return -1
    rng = np.random.default_rng([int(seed), RANDOM_KEY, INPUTS.index(input_)])
    return int(rng.integers(n))


def run_input(cell, scenario, input_: str, tiny: bool) -> tuple:
    """The four arms on one heap and input; returns (row, candidate rows)."""
    began = time.perf_counter()
    config = study_config(input_, tiny)
    cell.restore(scenario.state)
    before_objects = cell.ground_truth(with_touches=False)
    scene, n_seen = planning_scene_of(cell, scenario, config, before_objects)
    shear = rollout_policy(cell, scenario, BASELINE, config, scene, n_seen, before_objects)
    plans, scores, chosen, plan_ms = pool_and_choice(scene, config, scenario.seed)
    outcomes = [execute_measured(cell, scenario, plan, config, before_objects)
                for plan in plans]
    gains = [o['overall_gain'] for o in outcomes]
    pick = random_index(len(plans), scenario.seed, input_)
    oracle = int(np.argmax(gains)) if gains else -1
    shear_index = -1
    if shear['planned']:
        start, end = ([shear[f'push_{w}_{a}'] for a in 'xyz'] for w in ('start', 'end'))
        shear_index = next((i for i, p in enumerate(plans)
                            if np.allclose(p.start, start, atol=1e-9, rtol=0)
                            and np.allclose(p.end, end, atol=1e-9, rtol=0)), -1)
    message = '' if plans else 'no candidate push' if scene is not None else \
        'no planning scene'
    if plans and scores is None:
        message = 'sim_lookahead: the forward model could not load the scene'
    row = {'heap_id': scenario.heap_id, 'seed': scenario.seed, 'input': input_,
           'n_objects': len(before_objects), 'n_segmented': n_seen,
           'n_candidates': len(plans), 'q_overall_before': scenario.quality.overall,
           'gain_sim_lookahead': gains[chosen] if chosen >= 0 else 0.0,
           'gain_boundary_shear': shear['overall_gain'],
           'gain_random_candidate': gains[pick] if pick >= 0 else 0.0,
           'gain_oracle': gains[oracle] if oracle >= 0 else 0.0,
           'sim_lookahead_index': chosen, 'random_index': pick, 'oracle_index': oracle,
           'boundary_shear_index': shear_index,
           'sim_lookahead_predicted': scores[chosen] if chosen >= 0 else math.nan,
           'plan_ms_sim_lookahead': plan_ms, 'plan_ms_boundary_shear': shear['plan_time_ms'],
           'executed_boundary_shear': shear['executed'], 'message': message,
           'seconds': time.perf_counter() - began}
    candidates = [{'heap_id': scenario.heap_id, 'input': input_, 'index': i,
                   'source': plan.policy,
                   'predicted': scores[i] if scores is not None else math.nan,
                   'overall_gain': o['overall_gain'], 'executed': o['executed'],
                   'push_start_x': float(plan.start[0]), 'push_start_y': float(plan.start[1]),
                   'push_end_x': float(plan.end[0]), 'push_end_y': float(plan.end[1]),
                   'push_z': float(plan.start[2]), 'message': o['message']}
                  for i, (plan, o) in enumerate(zip(plans, outcomes))]
    return _plain_dict(row), [_plain_dict(c) for c in candidates]


def _plain_dict(row: dict) -> dict:
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()}


def run_heap(heap_id: int, heap_seed: int, inputs, tiny: bool, world) -> dict:
    """Algorithm 1 in the held-out world, then every input; a JSON-ready result."""
    from push_experiment.dataset import generate_scenario
    began = time.perf_counter()
    scenario, attempts = generate_scenario(heap_id, heap_seed, study_config('state', tiny),
                                           world.cell)
    result = {'heap_id': int(heap_id), 'seed': int(heap_seed), 'ok': scenario is not None,
              'reason': '' if scenario is not None else 'every attempt was discarded',
              'attempts': attempts, 'rows': [], 'candidates': [], 'drawn': {},
              'scenario': None if scenario is None else scenario.to_dict()}
    if scenario is not None:
        world.cell.restore(scenario.state)
        result['drawn'] = {str(k): v for k, v in world.cell.drawn.items()}
        result['generate_seconds'] = time.perf_counter() - began
        for input_ in inputs:
            row, cands = run_input(world.cell, scenario, input_, tiny)
            result['rows'].append(row)
            result['candidates'].extend(cands)
    result['seconds'] = time.perf_counter() - began
    return result


# ------------------------------------------------------------------ statistics
def paired_bootstrap_ci(diff, seed, resamples: int = BOOTSTRAP_RESAMPLES,
                        level: float = 0.95) -> tuple:
    """Percentile CI of the mean of ``diff`` over heap resamples (with replacement).

    ``seed``: int or sequence of int; the generator is ``default_rng([*seed, BOOTSTRAP_KEY])``.
    """
    d = np.asarray(diff, dtype=np.float64)
    if d.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng([*np.atleast_1d(seed).astype(int).tolist(), BOOTSTRAP_KEY])
    means = np.empty(int(resamples))
    for lo in range(0, int(resamples), 1000):           # bounded memory for large n
        idx = rng.integers(0, d.size, (min(1000, int(resamples) - lo), d.size))
        means[lo:lo + len(idx)] = d[idx].mean(axis=1)
    tail = (1.0 - level) / 2.0 * 100.0
    return (float(np.percentile(means, tail)), float(np.percentile(means, 100.0 - tail)))


def one_sided_paired_t(a, b) -> tuple:
    """(t, p) of the one-sided paired t-test H1: mean(a - b) > 0 (NaN when n < 2)."""
    from scipy import stats
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = a - b
    if d.size < 2:
        return (math.nan, math.nan)
    sd = float(np.std(d, ddof=1))
    if sd == 0.0:
        mean = float(d.mean())
        return (math.copysign(math.inf, mean) if mean else math.nan,
                0.0 if mean > 0 else 1.0 if mean < 0 else math.nan)
    t = float(d.mean() / (sd / math.sqrt(d.size)))
    return (t, float(stats.t.sf(t, d.size - 1)))


def summarize(rows: list, seed: int, resamples: int = BOOTSTRAP_RESAMPLES) -> dict:
    """Per input present in ``rows``: n, mean gain per arm, the paired test and CI.

    ``rows``: dicts with ``input``, ``heap_id`` and ``gain_<arm>`` for every arm of
    :data:`ARMS`. The bootstrap of input k (its index in :data:`INPUTS`) is seeded by
    ``[seed, k, BOOTSTRAP_KEY]``.
    """
    out = {'seed': int(seed), 'alpha': ALPHA, 'test': 'one-sided paired t-test, H1: '
           'mean(gain_sim_lookahead - gain_boundary_shear) > 0',
           'ci': f'95% percentile paired heap bootstrap, {resamples} resamples',
           'inputs': {}}
    for k, input_ in enumerate(INPUTS):
        sel = sorted((r for r in rows if r['input'] == input_), key=lambda r: r['heap_id'])
        if not sel:
            continue
        gains = {arm: np.array([float(r[f'gain_{arm}']) for r in sel]) for arm in ARMS}
        diff = gains[POLICY] - gains[BASELINE]
        t, p = one_sided_paired_t(gains[POLICY], gains[BASELINE])
        entry = {'n': len(sel)}
        entry.update({f'mean_gain_{arm}': float(gains[arm].mean()) for arm in ARMS})
        entry['sim_lookahead_minus_boundary_shear'] = {
            'mean': float(diff.mean()),
            'ci95': list(paired_bootstrap_ci(diff, [int(seed), k], resamples)),
            't': t, 'p_one_sided': p, 'significant': bool(p < ALPHA) if p == p else False}
        entry['sim_lookahead_minus_random_candidate'] = float(
            (gains[POLICY] - gains['random_candidate']).mean())
        entry['oracle_minus_sim_lookahead'] = float((gains['oracle'] - gains[POLICY]).mean())
        # Secondary, descriptive: the heaps some candidate improved (oracle gain > 0).
        keep = gains['oracle'] > 0
        sub = {'n': int(keep.sum())}
        sub.update({f'mean_gain_{arm}': float(gains[arm][keep].mean()) if keep.any()
                    else math.nan for arm in ARMS})
        sub['sim_lookahead_minus_boundary_shear_ci95'] = list(
            paired_bootstrap_ci(diff[keep], [int(seed), k, 1], resamples))
        entry['oracle_improvable'] = sub
        out['inputs'][input_] = entry
    present = [out['inputs'][i]['sim_lookahead_minus_boundary_shear']['significant']
               for i in INPUTS if i in out['inputs']]
    out['hypothesis_supported_on_both_inputs'] = bool(len(present) == len(INPUTS)
                                                      and all(present))
    return out


# ------------------------------------------------------------------------ run
_WORLD = None


def _world(tiny: bool, seed: int):
    """This process's held-out world for (tiny, seed), rebuilt when either changes."""
    global _WORLD
    if _WORLD is None or _WORLD.run_key != (tiny, seed):
        if _WORLD is not None:
            _WORLD.close()
        _WORLD = HeldoutStudyWorld(study_config('state', tiny), HeldoutDynamics(seed=seed))
        _WORLD.run_key = (tiny, seed)
    return _WORLD


def run_task(args: tuple) -> dict:
    """One heap in this process's world: (heap_id, heap_seed, master seed, inputs, tiny)."""
    global _WORLD
    heap_id, heap_seed, seed, inputs, tiny = args
    try:
        return run_heap(heap_id, heap_seed, inputs, tiny, _world(tiny, seed))
    except Exception as err:  # noqa: B902 - one bad heap must not end a long run
        if _WORLD is not None:
            _WORLD.close()
            _WORLD = None
        return {'heap_id': int(heap_id), 'seed': int(heap_seed), 'ok': False,
                'reason': f'error: {type(err).__name__}: {err}',
                'traceback': traceback.format_exc(), 'rows': [], 'candidates': []}


def _heap_file(out: str, heap_id: int) -> str:
    return os.path.join(out, 'heaps', f'heap_{int(heap_id):06d}.json')


def _write_json(path: str, data, indent: int | None = 1) -> None:
    os.makedirs(os.path.dirname(path) or '.', exist_ok=True)
    tmp = f'{path}.{os.getpid()}.tmp'
    with open(tmp, 'w') as f:
        json.dump(data, f, indent=indent, allow_nan=True)
    os.replace(tmp, path)


def _write_csv(path: str, rows: list, columns) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(columns))
        writer.writeheader()
        writer.writerows(rows)


def read_rows(path: str) -> list:
    """rows.csv as dicts (numbers parsed)."""
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r['heap_id'] = int(r['heap_id'])
        for arm in ARMS:
            r[f'gain_{arm}'] = float(r[f'gain_{arm}'])
    return rows


def run(heaps: int, seed: int, inputs, out: str, workers: int = 1, tiny: bool = False,
        resume: bool = False, command: str = '', first: int = 0) -> dict:
    """Run heaps ``first .. first + heaps - 1`` of ``seed``; write the outputs; the summary."""
    from push_experiment.cli import source_version
    from push_experiment.runner import heap_tasks
    inputs = tuple(i for i in INPUTS if i in inputs)
    settings = {'heaps': int(heaps), 'first': int(first), 'seed': int(seed),
                'inputs': list(inputs), 'tiny': bool(tiny),
                'configs': {i: study_config(i, tiny).to_dict() for i in inputs},
                'dynamics': asdict(HeldoutDynamics(seed=seed))}
    settings = json.loads(json.dumps(settings))
    os.makedirs(out, exist_ok=True)
    results, todo = {}, []
    for task in heap_tasks(heaps, seed, first):
        path = _heap_file(out, task.heap_id)
        if resume and os.path.exists(path):
            with open(path) as f:
                data = json.load(f)
            if data.get('settings') != settings:
                raise ValueError(f'expected {path} from the same run settings; use a new --out')
            results[task.heap_id] = data
        else:
            todo.append((task.heap_id, task.seed, seed, inputs, tiny))
    _write_json(os.path.join(out, 'config.json'),
                {'command': command, **settings, 'source': source_version()})

    def keep(result: dict) -> None:
        result['settings'] = settings
        _write_json(_heap_file(out, result['heap_id']), result, indent=None)
        results[result['heap_id']] = result
        print(f"heap {result['heap_id']}: ok={result['ok']} {result['seconds']:.1f} s"
              if 'seconds' in result else f"heap {result['heap_id']}: {result['reason']}",
              flush=True)

    if workers <= 1:
        for task in todo:
            keep(run_task(task))
    else:
        with multiprocessing.get_context('spawn').Pool(workers) as pool:
            for result in pool.imap_unordered(run_task, todo):
                keep(result)
    ordered = [results[h] for h in sorted(results)]
    rows = [r for res in ordered for r in res['rows']]
    _write_csv(os.path.join(out, 'rows.csv'), rows, ROW_COLUMNS)
    _write_csv(os.path.join(out, 'candidates.csv'),
               [c for res in ordered for c in res['candidates']], CANDIDATE_COLUMNS)
    summary = summarize(rows, seed)
    summary['failed_heaps'] = [{'heap_id': res['heap_id'], 'reason': res['reason']}
                               for res in ordered if not res['ok']]
    _write_json(os.path.join(out, 'summary.json'), summary)
    return summary


def main(argv=None) -> int:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(prog='python -m push_experiment.lookahead_heldout',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('--heaps', type=int, default=400)
    parser.add_argument('--first', type=int, default=0)
    parser.add_argument('--seed', type=int, required=True)
    parser.add_argument('--input', nargs='+', choices=INPUTS, default=list(INPUTS))
    parser.add_argument('--out', required=True)
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--resume', action='store_true')
    parser.add_argument('--tiny', action='store_true',
                        help='4-5 objects, 20 grasps x 8 samples (tests, not the study)')
    parser.add_argument('--summarize-only', action='store_true')
    args = parser.parse_args(argv)
    if args.summarize_only:
        summary = summarize(read_rows(os.path.join(args.out, 'rows.csv')), args.seed)
        _write_json(os.path.join(args.out, 'summary.json'), summary)
    else:
        summary = run(args.heaps, args.seed, args.input, args.out, args.workers, args.tiny,
                      args.resume, ' '.join(['python -m push_experiment.lookahead_heldout']
                                            + list(sys.argv[1:] if argv is None else argv)),
                      args.first)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
