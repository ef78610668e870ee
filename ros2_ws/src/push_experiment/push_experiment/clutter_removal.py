"""Clutter removal: the cell cycle empties bins, measured with VGN's protocol.

    python -m push_experiment.clutter_removal --scene pile_5 pile_10 packed_5 \
        --rounds 100 --hard-heaps 200 --seed 26 --workers 2 \
        --modes grasp_only threshold:boundary_shear value:sim_lookahead --out DIR

The protocol of Breyer et al. 2020 (VGN) in our bin, one round per scene draw: the
objects are dropped as a pile or placed packed (:mod:`push_experiment.clutter_scenes`),
then every mode runs the cell cycle on the same start until the round stops. Each step
observes with the sim PhoXi and runs the cycle's own step code
(:func:`push_experiment.cell_cycle_study.run_cycle` over its :class:`StudyIO`: segmentation,
/evaluate_grasps, /plan_push, grasp and push execution as the nodes call them).

One stop rule for every mode: the bin is seen empty, the mode has no action (no grasp
and no push), or ``--max-failures`` (VGN's 2) failed actions in a row. A failed action
is a grasp that picked nothing, a refused push, a push that moved nothing (observed), or
an action after which an object had left the bin volume without the gripper
("ejected", found from the sim state: never a pick). ``grasp_only`` grasps its best
collision-free grasp within the tilt limit and stroke whatever its quality (it never
pushes, and asks grasp_quality for grasps of quality 0 too: ``push_cell.step``).

Scenes: ``pile``/``packed`` (``--objects-per-round``) or ``pile_<n>``/``packed_<n>``,
``--rounds`` each; ``--hard-heaps H`` adds ``hard_heaps``: H Algorithm-1 leftover heaps
(``dataset.generate_scenario``, the heaps of ``cell_cycle_study``), one round each.
``--objects DIR`` draws the objects from a VGN-layout folder (``DIR/*.urdf``, meshes
beside them) instead of the project's set. ``--no-retry-map`` turns the cycle's retry
map off (``push_cell.step.MissedGrasps``: grasps on an object that missed on an earlier
scene are then rated by their quality as it is), ``--retry-map FILE`` uses the map of a
``retry_calibration`` json: the same rounds with and without a map.

Grasps are planned on the YuMi model first, as the real driver plans them
(``StudyIO.arm_check``): one no arm reaches is refused before anything moves, a failed
grasp with ``failure`` ``refused`` and ``motion_model`` ``refused`` in ``grasps.csv``.
Cell time: each grasp's YuMi motion (``yumi_motion.grasp_motion.plan_grasp`` from home
to the place pose and back, plus :data:`GRIPPER_SECONDS` to close and to open), each
push's simulated arm time and settling (``PushResult.duration``), plus the measured wall
time of segmentation, grasp evaluation and push planning.

Outputs in ``--out``: ``rounds.csv`` (:data:`ROUND_COLUMNS`), ``grasps.csv``
(:data:`GRASP_COLUMNS`), ``pushes.csv`` (:data:`PUSH_COLUMNS`: every executed push, its
score clipped to [0, 1] and whether the next action picked), ``summary.json``
(:func:`push_experiment.clutter_metrics.summarize`, with ``push_calibration`` of the value
modes), ``config.json``; written every few rounds while running (``complete`` false
until the last).
"""

import argparse
import csv
from dataclasses import asdict
import json
import multiprocessing
import os
import platform
import sys
import time
import zlib

import numpy as np
from push_experiment import clutter_metrics, clutter_scenes
from push_experiment.cell_cycle_study import (add_run_arguments, cycle_params_of,
                                              GRASP_POSITION_NOISE, GRASP_ROTATION_NOISE,
                                              modes_of, run_cycle, SCAN_MULTIPLIER,
                                              StudyIO)
from push_experiment.config import StudyConfig
from push_experiment.grasp_calibration import add_jaw_rerank_arguments

MODES_DEFAULT = ('grasp_only', 'threshold:boundary_shear', 'threshold:max_clearance',
                 'value:sim_lookahead')
HARD_HEAPS = 'hard_heaps'
#: VGN's stop rule: two failed actions in a row end a round.
MAX_FAILURES = 2
#: Seconds the real driver gives the gripper to close (and here to open too):
#: yumi_driver_sim ``DriverParams.gripper_time``.
GRIPPER_SECONDS = 1.0
#: Write the outputs after this many finished rounds.
WRITE_EVERY = 10
ROUND_COLUMNS = ('scene', 'round_id', 'seed', 'mode', 'objects', 'picks', 'grasps',
                 'grasp_failures', 'pushes', 'pushes_without_motion', 'ejected', 'actions',
                 'failures', 'cleared', 'objects_left', 'stop_reason', 'motion_seconds',
                 'planning_seconds', 'cell_seconds', 'wall_seconds', 'error')
#: ``target``: the object the gripper closed or sealed on (misses too; '' when none);
#: ``retried``: the cycle's memory held the grasp's object as one that missed on an
#: earlier scene (its grasps rated by the retry map, the identity by default);
#: ``motion_model``: ``yumi`` (timed on the YuMi model's plan of the grasp), ``refused``
#: (no arm reaches it or the grasp check refused it: not executed, no time), ``sim`` (the
#: free gripper's time, only with ``StudyIO.arm_check`` off).
GRASP_COLUMNS = ('scene', 'round_id', 'mode', 'grasp', 'gripper', 'predicted_quality',
                 'success', 'failure', 'object_id', 'ejected', 'motion_seconds',
                 'motion_model', 'message', 'target', 'retried')
PUSH_COLUMNS = ('scene', 'round_id', 'mode', 'push', 'predicted', 'picked_next')


class ClutterIO(StudyIO):
    """:class:`StudyIO` that also finds ejected objects, times motions and logs grasps.

    After every grasp or push the objects that left the bin without the gripper
    (:func:`clutter_scenes.ejected_objects`) are taken out of the world and kept in
    ``ejected`` until the step's caller counts them.
    """

    def __init__(self, cell, seed: int, bin_size):
        super().__init__(cell, seed, bin_size)
        self.ejected, self.grasp_log = [], []
        self.motion_seconds = 0.0

    def _ejected_since(self, before: list, picked) -> list:
        from push_sim import heap
        poses = {i: heap.body_pose(self.cell.client, b) for i, b in self.cell.bodies.items()}
        out = clutter_scenes.ejected_objects(before, poses, picked, self.bin_size)
        self.cell.remove_escaped()
        self.ejected += out
        return out

    def grasp(self, grasp) -> tuple[bool, str]:
        before = list(self.cell.bodies)
        ok, message = super().grasp(grasp)
        outcome = self.last_grasp
        target = outcome.object_id if outcome is not None else None
        picked = target if outcome is not None and outcome.success else None
        ejected = self._ejected_since(before, picked)
        if self.last_grasp_plan is not None:
            seconds, model = plan_seconds(self.last_grasp_plan), 'yumi'
        elif outcome is None:       # refused (by the arm model or the grasp check)
            seconds, model = 0.0, 'refused'
        else:                       # arm_check off: the free gripper's simulated time
            seconds, model = outcome.duration, 'sim'
        self.motion_seconds += seconds
        self.grasp_log.append({
            'grasp': len(self.grasp_log), 'gripper': grasp.kind,
            'predicted_quality': round(float(grasp.quality), 6), 'success': bool(ok),
            'failure': '' if ok else (outcome.failure if outcome is not None else 'refused'),
            'object_id': '' if picked is None else int(picked), 'ejected': len(ejected),
            'motion_seconds': round(float(seconds), 3), 'motion_model': model,
            'message': message, 'target': '' if target is None else int(target)})
        return ok, message

    def push(self, push) -> tuple[bool, str]:
        before = list(self.cell.bodies)
        ok, message = super().push(push)
        if self.last_push is not None:
            self.motion_seconds += float(self.last_push.duration)
        self._ejected_since(before, None)
        return ok, message


def plan_seconds(plan) -> float:
    """Seconds of a GraspPlan's motion (approach, lift, place, return) and the gripper
    closing and opening (:data:`GRIPPER_SECONDS` each)."""
    paths = (plan.approach_t, plan.lift_t, plan.place_t, plan.return_t)
    return float(sum(t[-1] for t in paths) + 2 * GRIPPER_SECONDS)


def round_seed(master: int, scene: str, index: int) -> int:
    """Seed of round ``index`` of ``scene``: SeedSequence([master, crc32(scene)],
    spawn_key=(index,)), first uint32 word."""
    ss = np.random.SeedSequence([int(master), zlib.crc32(scene.encode())],
                                spawn_key=(int(index),))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def round_tasks(scenes: list, rounds: int, hard_heaps: int, seed: int,
                objects_per_round: int) -> list:
    """One task per round, interleaved across scenes (a partial run covers them all)."""
    from push_experiment.runner import heap_seed
    per_scene = []
    for name in scenes:
        if name == HARD_HEAPS:
            per_scene.append([{'scene': name, 'round_id': i, 'seed': heap_seed(seed, i),
                               'kind': HARD_HEAPS, 'n': 0} for i in range(hard_heaps)])
            continue
        kind, n = clutter_scenes.parse_scene_name(name, objects_per_round)
        per_scene.append([{'scene': name, 'round_id': i, 'seed': round_seed(seed, name, i),
                           'kind': kind, 'n': n} for i in range(rounds)])
    longest = max((len(t) for t in per_scene), default=0)
    return [t[i] for i in range(longest) for t in per_scene if i < len(t)]


_OBJECT_SETS = {}


def _object_set(folder: str | None):
    if folder and folder not in _OBJECT_SETS:
        _OBJECT_SETS[folder] = clutter_scenes.load_object_set(folder)
    return _OBJECT_SETS.get(folder) if folder else None


def start_scene(cell, task: dict, objects_dir: str | None):
    """The task's RoundScene (None: Algorithm 1 discarded every attempt of the heap)."""
    if task['kind'] == HARD_HEAPS:
        from push_experiment.dataset import generate_scenario
        scenario, _ = generate_scenario(task['round_id'], task['seed'], StudyConfig(), cell)
        if scenario is None:
            return None
        return clutter_scenes.round_from_heap(task['scene'], task['round_id'], task['seed'],
                                              scenario.state)
    return clutter_scenes.generate_round(cell, task['scene'], task['round_id'], task['seed'],
                                         task['kind'], task['n'], _object_set(objects_dir))


def round_io(cell, seed: int, quality: dict | None = None) -> ClutterIO:
    """The round's IO, its grasp quality settings with ``quality``'s fields set."""
    from dataclasses import replace
    io = ClutterIO(cell, seed, cell.config.bin.size)
    if quality:
        io.quality = replace(io.quality, **quality)
    return io


def run_round(cell, scene, mode: str, overrides: dict, quality: dict | None = None
              ) -> tuple:
    """One mode's round from ``scene`` (loaded first): (record, grasp rows, push rows).
    ``quality``: fields of grasp_quality_node's ``QualityParams`` set otherwise (e.g.
    ``jaw_rerank``)."""
    from push_cell.step import clip_quality
    params = cycle_params_of(mode, **overrides)
    start = time.perf_counter()
    clutter_scenes.load_round(cell, scene)
    io = round_io(cell, scene.seed, quality)
    steps = []

    def after_step(result, counters):
        counters.record_ejected(len(io.ejected))
        io.ejected = []
        if result.action == 'grasp' and io.grasp_log:
            io.grasp_log[-1]['retried'] = bool(result.retried)
        steps.append({'action': result.action, 'success': result.success,
                      'predicted': clip_quality(getattr(result.target, 'score', 0.0))
                      if result.action == 'push' else None})

    why, c = run_cycle(io, params, after_step)
    n = len(scene.objects)
    cell_seconds = io.motion_seconds + io.planning_seconds
    record = {'scene': scene.scene, 'round_id': scene.round_id, 'seed': scene.seed,
              'mode': mode, 'objects': n, 'picks': c.picks,
              'grasps': c.picks + c.grasp_failures, 'grasp_failures': c.grasp_failures,
              'pushes': c.pushes, 'pushes_without_motion': c.pushes_without_motion,
              'ejected': c.ejected, 'actions': c.actions,
              'failures': c.failures + c.pushes_without_motion,
              'cleared': int(c.picks >= n), 'objects_left': len(cell.bodies),
              'stop_reason': why, 'motion_seconds': round(io.motion_seconds, 3),
              'planning_seconds': round(io.planning_seconds, 3),
              'cell_seconds': round(cell_seconds, 3),
              'wall_seconds': round(time.perf_counter() - start, 3), 'error': ''}
    base = {'scene': scene.scene, 'round_id': scene.round_id, 'mode': mode}
    pushes = [{**base, 'push': i, 'predicted': round(p, 6), 'picked_next': picked}
              for i, (p, picked) in enumerate(clutter_metrics.push_outcomes(steps))]
    return record, [{**base, **g} for g in io.grasp_log], pushes


def run_round_task(task: dict, modes: list, overrides: dict, objects_dir: str | None,
                   quality: dict | None = None) -> tuple:
    """The task's scene, then every mode on it: (records, grasp rows, push rows).

    An exception in a mode, or a scene the sim cannot build (an object model it cannot
    load: random_urdfs/168's mesh is NaN), is recorded in the ``error`` of the mode's
    record (that round is left out of the summary) rather than raised: one bad round
    must not end a long run.
    """
    from push_experiment.runner import _process_world
    cell = _process_world(StudyConfig()).cell
    base = {'scene': task['scene'], 'round_id': task['round_id'], 'seed': task['seed']}
    try:
        scene = start_scene(cell, task, objects_dir)
    except ValueError as err:
        why = f'the scene could not be built: {type(err).__name__}: {err}'
        return [{**base, 'mode': mode, 'error': why} for mode in modes], [], []
    if scene is None:
        return [], [], []
    records, grasps, pushes = [], [], []
    for mode in modes:
        try:
            record, rows, pushed = run_round(cell, scene, mode, overrides, quality)
        except Exception as err:  # noqa: B902 - recorded, the round is left out
            record, rows, pushed = {**base, 'mode': mode,
                                    'error': f'{type(err).__name__}: {err}'}, [], []
        records.append(record)
        grasps += rows
        pushes += pushed
    return records, grasps, pushes


def _pool_call(args: tuple) -> tuple:
    return run_round_task(*args)


def run_rounds(tasks: list, modes: list, overrides: dict, objects_dir: str | None,
               workers: int = 1, collect=None, quality: dict | None = None) -> tuple:
    """Run every task; ``collect(records, grasp rows, push rows)`` after each; the sorted
    results (:func:`sort_results`); ``quality`` as :func:`run_round`'s."""
    jobs = [(t, list(modes), dict(overrides), objects_dir, dict(quality or {}))
            for t in tasks]
    results = []
    if workers <= 1 or len(jobs) <= 1:
        iterator = map(_pool_call, jobs)
        pool = None
    else:
        pool = multiprocessing.get_context('spawn').Pool(min(workers, len(jobs)))
        iterator = pool.imap_unordered(_pool_call, jobs)
    try:
        for result in iterator:
            results.append(result)
            if collect:
                collect(*result)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    return sort_results(results, modes)


def sort_results(results: list, modes: list) -> tuple:
    """(records, grasp rows, push rows) of ``results`` (one such triple per task), each
    sorted by scene, round, mode order, then grasp or push."""
    order = {m: i for i, m in enumerate(modes)}
    key = (lambda r: (r['scene'], int(r['round_id']), order[r['mode']],
                      int(r.get('grasp', r.get('push', 0)))))
    return tuple(sorted((row for result in results for row in result[k]), key=key)
                 for k in range(3))


def machine() -> dict:
    """Where the run ran (the cell times' planning part depends on it)."""
    import pybullet
    return {'node': platform.node(), 'processor': platform.processor() or platform.machine(),
            'cpus': os.cpu_count(), 'python': platform.python_version(),
            'pybullet': pybullet.getAPIVersion()}


def _write_csv(path: str, rows: list, columns: tuple) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction='ignore')
        writer.writeheader()
        writer.writerows(rows)


def write_outputs(records: list, grasps: list, pushes: list, modes: list, scenes: list,
                  out: str, run: dict, complete: bool, objects_run: bool = False) -> dict:
    """rounds.csv, grasps.csv, pushes.csv, summary.json and config.json in ``out``; the
    summary.

    ``run``: what config.json records besides ``complete`` (command, source, seeds, ...).
    ``objects_run`` (an ``--objects`` run, one scene): the summary also has a top-level
    ``modes``, a copy of that scene's (INTERFACES.md).
    """
    from push_experiment.cycle_summary import RESAMPLES
    os.makedirs(out, exist_ok=True)
    _write_csv(os.path.join(out, 'rounds.csv'), records, ROUND_COLUMNS)
    _write_csv(os.path.join(out, 'grasps.csv'), grasps, GRASP_COLUMNS)
    _write_csv(os.path.join(out, 'pushes.csv'), pushes, PUSH_COLUMNS)
    summary = clutter_metrics.summarize(records, modes, scenes, pushes=pushes)
    if objects_run and len(scenes) == 1:
        summary['modes'] = summary['scenes'][scenes[0]]['modes']
    for name, data in (('summary.json', summary),
                       ('config.json', {**run, 'complete': bool(complete),
                                        'bootstrap_resamples': RESAMPLES})):
        with open(os.path.join(out, name), 'w') as f:
            json.dump(data, f, indent=1)
            f.write('\n')
    return summary


def run_config(argv: list, args, modes: list, scenes: list, overrides: dict,
               source: dict) -> dict:
    """config.json's content (without ``complete``)."""
    from push_experiment.cell_cycle_study import (CAMERA_STREAM, GRASP_STREAM,
                                                  PLANNER_STREAM, QUALITY_SEED)
    from push_experiment.cycle_summary import BOOTSTRAP_SEED
    return {'command': ' '.join(['python -m push_experiment.clutter_removal'] + argv),
            'source': source, 'machine': machine(), 'scenes': scenes, 'modes': modes,
            'rounds': args.rounds, 'hard_heaps': args.hard_heaps,
            'objects_per_round': args.objects_per_round,
            'objects': os.path.abspath(args.objects) if args.objects else
            'project set (random_urdfs 000..799 and generated shapes)',
            'seeds': {'master': args.seed,
                      'round': 'SeedSequence([master, crc32(scene)], spawn_key=(i,))',
                      'hard_heaps': 'SeedSequence(master, spawn_key=(i,))',
                      'scene_draw': '[round seed, 0]', 'bootstrap': BOOTSTRAP_SEED,
                      'quality': QUALITY_SEED,
                      'streams': {'camera': CAMERA_STREAM, 'planner': PLANNER_STREAM,
                                  'grasp': GRASP_STREAM}},
            'cycle_params': {m: asdict(cycle_params_of(m, **overrides)) for m in modes},
            'quality_overrides': quality_of(args),
            'scan_multiplier': SCAN_MULTIPLIER, 'gripper_seconds': GRIPPER_SECONDS,
            'grasp_execution_noise': {'position': GRASP_POSITION_NOISE,
                                      'rotation': GRASP_ROTATION_NOISE}}


def quality_of(args) -> dict:
    """The QualityParams fields the command line sets (``--[no-]jaw-rerank``)."""
    return {} if args.jaw_rerank is None else {'jaw_rerank': bool(args.jaw_rerank)}


def parse_args(argv: list):
    """(args, modes, scenes, overrides); ValueError naming the first bad argument."""
    p = argparse.ArgumentParser(prog='python -m push_experiment.clutter_removal',
                                description=__doc__.splitlines()[0])
    p.add_argument('--scene', nargs='+', default=[],
                   help='pile, packed, pile_<n>, packed_<n> or hard_heaps (with --rounds)')
    p.add_argument('--objects-per-round', type=int, default=5)
    p.add_argument('--rounds', type=int, default=100, help='rounds per scene (default 100)')
    p.add_argument('--hard-heaps', type=int, default=0,
                   help='add the hard_heaps scene: this many Algorithm-1 leftover heaps')
    p.add_argument('--max-failures', type=int, default=MAX_FAILURES,
                   help='failed actions in a row that end a round (default 2, VGN)')
    p.add_argument('--objects', default=None,
                   help='a VGN-layout folder of URDF files (default: the project set)')
    retry = p.add_mutually_exclusive_group()
    retry.add_argument('--no-retry-map', action='store_true',
                       help='rate grasps on an object that missed before by their quality '
                            "as it is (the cycle's retry map off)")
    add_jaw_rerank_arguments(p, "grasp_quality_node's default")
    retry.add_argument('--retry-map', default=None,
                       help="the retry map of a retry_calibration json ('map') instead of "
                            "the cycle's default")
    add_run_arguments(p, 26, MODES_DEFAULT)
    args = p.parse_args(argv)
    modes = modes_of(args.modes)
    overrides = {'max_consecutive_failures': args.max_failures}
    if args.no_retry_map:
        from grasp_quality.calibration import IDENTITY_MAP
        overrides.update(retry_calibration_predicted=IDENTITY_MAP[0],
                         retry_calibration_picked=IDENTITY_MAP[1])
    if args.retry_map is not None:
        from push_experiment.retry_calibration import read_map
        knots = read_map(args.retry_map)
        overrides.update(retry_calibration_predicted=knots[0],
                         retry_calibration_picked=knots[1])
    for name, value, least in (('--rounds', args.rounds, 1), ('--workers', args.workers, 1),
                               ('--seed', args.seed, 0), ('--hard-heaps', args.hard_heaps, 0),
                               ('--objects-per-round', args.objects_per_round, 1),
                               ('--max-failures', args.max_failures, 1)):
        if value < least:
            raise ValueError(f'expected {name} >= {least}, got {value}')
    scenes = list(dict.fromkeys(args.scene))
    if args.hard_heaps and HARD_HEAPS not in scenes:
        scenes.append(HARD_HEAPS)
    if HARD_HEAPS in scenes and not args.hard_heaps:
        args.hard_heaps = args.rounds
    if not scenes:
        raise ValueError('expected at least one scene (--scene pile|packed|pile_<n>|'
                         'packed_<n>|hard_heaps, or --hard-heaps H), got none')
    for name in scenes:
        if name != HARD_HEAPS:
            clutter_scenes.parse_scene_name(name, args.objects_per_round)
    if args.objects is not None:
        if HARD_HEAPS in scenes:
            raise ValueError('expected no hard_heaps with --objects (Algorithm-1 heaps are '
                             "drawn from the project's set), got both")
        clutter_scenes.load_object_set(args.objects)
    for mode in modes:
        cycle_params_of(mode, **overrides)
    return args, modes, scenes, overrides


def main(argv=None) -> int:
    """Command line (see the module docstring); exit 2 on bad arguments."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args, modes, scenes, overrides = parse_args(argv)
    except ValueError as err:
        print(f'clutter_removal: error: {err}', file=sys.stderr)
        return 2
    from push_experiment.cli import source_version
    run = run_config(argv, args, modes, scenes, overrides, source_version())
    tasks = round_tasks(scenes, args.rounds, args.hard_heaps, args.seed,
                        args.objects_per_round)
    done = []

    def collect(records, grasps, pushes):
        done.append((records, grasps, pushes))
        for r in records:
            print(json.dumps({k: r.get(k) for k in ROUND_COLUMNS}), file=sys.stderr,
                  flush=True)
        if len(done) % WRITE_EVERY == 0:
            write_outputs(*sort_results(done, modes), modes, scenes, args.out, run, False,
                          objects_run)

    objects_run = args.objects is not None
    results = run_rounds(tasks, modes, overrides, args.objects, args.workers, collect,
                         quality_of(args))
    summary = write_outputs(*results, modes, scenes, args.out, run, True, objects_run)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
