"""The cell cycle on Algorithm-1 heaps, in-process: grasp-only against cycles with pushes.

    python -m push_experiment.cell_cycle_study --heaps 200 --seed 12 --workers 2 \
        --modes grasp_only threshold:boundary_shear value:sim_lookahead --out DIR

Every heap is an Algorithm-1 scenario (``dataset.generate_scenario`` with
``StudyConfig()``: objects 000..799 and generated shapes), the same heap for every mode.
Each mode then runs the cell cycle on it with the code the graph runs:
:func:`push_cell.step.cycle_step` (decision and bookkeeping of ``cell_cycle_node``),
stopping by :func:`push_cell.cycle.stop_reason` with ``CycleParams`` defaults, over an IO
(:class:`StudyIO`) that calls in-process what the nodes call:

- capture: the sim camera's frame fusing ``SCAN_MULTIPLIER`` scans
  (``push_sim.camera``, the driver's ``scan_multiplier``), the sim driver's
  camera (its default pose and 640 x 480 image, what the graph decides on); a new frame
  after every motion (a grasp, or a push the arm started), as the sim driver publishes;
- segmentation: ``push_perception.pipeline.segment_cloud`` (segmentation_node's
  defaults, the pose as ``sensor_to_bin``); no object = the bin seen empty only where
  segmentation_node would publish an empty scene (``sanity.empty_scene_problem`` with
  its defaults: enough floor points and coverage, no unseen or raised floor patch), else
  no scene (the cycle stops);
- /evaluate_grasps: ``push_core.scene_check.check_scene`` then
  ``grasp_quality.evaluate_observed_scene`` with grasp_quality_node's defaults
  (``GraspQualityNodeParams().quality_params()``: the noise calibrated on observed
  clouds) and its seed 0 per request; points, footprints and heights
  rounded to float32 as the messages carry them;
- /plan_push: ``push_planner.policies.plan_push`` (the registry) on the segments'
  footprints (no points, as planner_node), ``PlannerConfig()``, one generator per heap
  and mode (planner_node keeps one per process);
- the contact check before a push (``CycleParams.min_contact_points``): the target
  segment's points rounded to float32, as its ObjectCluster carries them;
- /execute_push: ``SimCell.execute_push`` on ``rollout.StudyWorld``'s cell (the study's
  speeds and workspace);
- /execute_grasp: ``push_sim.grasp_execution.execute_grasp`` with
  ``object_id=None`` and the observed grasp's pose, execution error
  ``GraspExecParams(position_noise=0.002, rotation_noise=0.02)`` seeded per heap and
  action.

Outputs in ``--out``: ``heaps.csv`` (one row per heap and mode, :data:`RECORD_COLUMNS`),
``summary.json`` (:func:`push_experiment.cycle_summary.summarize`) and ``config.json``.
"""

import argparse
import csv
from dataclasses import asdict
import json
import multiprocessing
import os
import sys
import time

import numpy as np

from push_experiment.config import CELL_GRASP_ERROR, CELL_SCAN_MULTIPLIER, StudyConfig

MODES_DEFAULT = ('grasp_only', 'threshold:boundary_shear', 'value:sim_lookahead')
#: Scans fused per frame (the sim driver's scan_multiplier; issue 12's noise floor).
SCAN_MULTIPLIER = CELL_SCAN_MULTIPLIER
#: Execution error of every grasp (m per axis, rad rotation vector).
GRASP_POSITION_NOISE, GRASP_ROTATION_NOISE = CELL_GRASP_ERROR
#: grasp_quality_node's ``seed`` default: every request evaluated with this generator.
QUALITY_SEED = 0
#: Seed streams below a heap's seed (camera frames, planner, grasp execution error).
CAMERA_STREAM, PLANNER_STREAM, GRASP_STREAM = 1, 2, 3
RECORD_COLUMNS = ('heap_id', 'seed', 'mode', 'objects_start', 'picks', 'pushes',
                  'pushes_without_motion', 'pushes_without_contact', 'grasp_failures',
                  'failures', 'actions', 'objects_left', 'stop_reason', 'q_overall_start',
                  'seconds', 'error')


class StudyStepError(RuntimeError):
    """What makes the node's step raise StepError (a refused scene): the cycle stops."""


def cycle_params_of(mode: str, **overrides):
    """``CycleParams`` of a mode name: ``grasp_only``, ``threshold:<policy>``,
    ``value:<policy>``; ``overrides`` (e.g. ``max_actions``) and defaults otherwise.

    Raises
    ------
    ValueError
        An unknown mode or policy (the installed ones are listed), a bad override.
    """
    from push_cell.params import params_from_values
    from push_planner.registry import check_policy_name
    if mode == 'grasp_only':
        return params_from_values({**overrides, 'decision': 'grasp_only'})
    decision, _, policy = mode.partition(':')
    if decision not in ('threshold', 'value') or not policy:
        raise ValueError(f"expected mode 'grasp_only', 'threshold:<policy>' or "
                         f"'value:<policy>', got {mode!r}")
    check_policy_name(policy)
    return params_from_values({**overrides, 'decision': decision, 'policy': policy})


class StudyIO:
    """The cycle's IO on one simulated heap (see the module docstring).

    Scenes are lists of ``push_perception.objects.SegmentedObject``. ``seed`` seeds the
    heap's streams (camera frames, planner, grasp execution error).

    What happened is kept for the caller: ``planning_seconds`` (wall time of
    segmentation, /evaluate_grasps, /plan_push and, with ``arm_check``, the arm's grasp
    plan: what the cell computes between motions), ``last_grasp`` (the ``GraspOutcome``
    of the latest grasp, None when it was refused), ``last_grasp_plan`` (its
    ``GraspPlan`` on the YuMi model, None when refused or not planned) and
    ``last_push`` (the latest ``PushResult``, None when refused).

    With ``arm_check`` (the default) every grasp is planned on the YuMi model from home
    to :data:`~yumi_motion.grasp_motion.DEFAULT_PLACE_POSE` first, as the real driver
    plans it, and one no arm reaches is refused without moving (``grasp refused: ...``):
    the sim's free gripper would execute it, the cell cannot.
    """

    arm_check = True

    def __init__(self, cell, seed: int, bin_size):
        from dataclasses import replace
        from push_perception.pipeline import SegmentationConfig
        self.cell, self.seed = cell, int(seed)
        self.bin_size = tuple(float(v) for v in bin_size)
        self.camera = replace(cell.config.camera, scan_multiplier=SCAN_MULTIPLIER)
        self.segmentation = SegmentationConfig(bin_size=self.bin_size,
                                               sensor_to_bin=tuple(cell.sensor_to_bin))
        self.quality = quality_node_params()
        self.planner_rng = np.random.default_rng([self.seed, PLANNER_STREAM])
        self.frames = self.grasps = 0
        self.scene = None          # the latest frame's scene (None: no frame since a motion)
        self.planning_seconds = 0.0
        self.last_grasp = self.last_push = self.last_grasp_plan = None

    # ---------------------------------------------------------------- capture
    def current_scene(self):
        """The scene of the latest frame; a new frame if the heap may have moved since."""
        if self.scene is None:
            self.scene = self._capture()
        return self.scene

    def _capture(self):
        from push_perception import sanity
        from push_perception.pipeline import segment_cloud
        from push_sim import camera
        key = [self.seed, CAMERA_STREAM, self.frames]
        self.frames += 1
        points, _ = camera.render_cloud(self.cell.client, self.camera,
                                        camera.scan_generators(key, SCAN_MULTIPLIER))
        start = time.perf_counter()
        objects = segment_cloud(points, self.segmentation)
        problem = None
        if not objects:
            cfg = self.segmentation
            columns = tuple(points[..., i] for i in range(3))
            sample = sanity.bin_frame_sample(sanity.sample_points(columns), cfg.sensor_to_bin)
            problem, _ = sanity.empty_scene_problem(columns, cfg.sensor_to_bin, cfg.bin_size,
                                                    cfg.floor_band, cfg.wall_margin,
                                                    cfg.refit_floor, sample_bin=sample)
        self.planning_seconds += time.perf_counter() - start
        if problem is not None:
            raise StudyStepError(f'no scene: {problem[1]}')
        return objects

    # ---------------------------------------------------------------- CycleIO
    def evaluate(self, scene, include_zero_quality: bool = False):
        from dataclasses import replace
        from grasp_quality.evaluate import evaluate_observed_scene
        from grasp_quality.scene import ObservedObject
        from push_cell.step import Evaluation
        from push_core.scene_check import check_scene
        start = time.perf_counter()
        try:
            data = [object_data(o) for o in scene]
            check_scene(_scene_data(data), self.bin_size)
            objects = [ObservedObject(d.points, d.id, footprint=d.footprint,
                                      height=d.height if d.height > 0.0 else None)
                       for d in data]
            quality = replace(self.quality, include_zero_quality=include_zero_quality)
            result = evaluate_observed_scene(objects, None, self.bin_size, quality,
                                             np.random.default_rng(QUALITY_SEED))
        except ValueError as err:
            raise StudyStepError(f'/evaluate_grasps refused the scene: bad request: '
                                 f'{err}') from None
        finally:
            self.planning_seconds += time.perf_counter() - start
        grasps = tuple(result.best_grasps)
        return Evaluation(float(result.q_overall), grasps, tuple(g.quality for g in grasps))

    def plan(self, scene, policy: str):
        start = time.perf_counter()
        try:
            return self._plan(scene, policy)
        finally:
            self.planning_seconds += time.perf_counter() - start

    def _plan(self, scene, policy: str):
        from push_cell.step import PlanAnswer
        from push_core.scene_check import check_scene
        from push_planner.policies import plan_push, PlanFailure
        from push_planner.registry import PolicyLoadError
        from push_planner.scene import BinGeometry, PlannerConfig, Scene, SceneObject
        try:
            data = [object_data(o, with_points=False) for o in scene]
            check_scene(_scene_data(data), self.bin_size)
            planner_scene = Scene(tuple(SceneObject(id=d.id, centroid=d.centroid,
                                                    footprint=d.footprint, height=d.height)
                                        for d in data), BinGeometry(self.bin_size))
            result = plan_push(planner_scene, policy, PlannerConfig(), self.planner_rng)
        except ValueError as err:
            return PlanAnswer(False, message=f'bad request: {err}')
        except PolicyLoadError as err:
            return PlanAnswer(False, message=str(err))
        if isinstance(result, PlanFailure):
            return PlanAnswer(False, message=result.reason)
        return PlanAnswer(True, result, float(result.score), f'{policy}: object '
                          f'{result.object_id}, score {result.score:.4g}')

    def grasp(self, grasp) -> tuple[bool, str]:
        import pybullet
        from push_sim.grasp_execution import execute_grasp, GraspExecParams
        params = GraspExecParams(position_noise=GRASP_POSITION_NOISE,
                                 rotation_noise=GRASP_ROTATION_NOISE)
        rng = np.random.default_rng([self.seed, GRASP_STREAM, self.grasps])
        self.grasps += 1
        self.scene = None       # whatever happened, the heap may have moved: a new frame
        self.last_grasp = self.last_grasp_plan = None
        if self.arm_check:
            from yumi_motion.grasp_motion import DEFAULT_PLACE_POSE, GraspRefused
            start = time.perf_counter()
            try:
                self.last_grasp_plan = self.cell.plan_grasp(
                    grasp.kind, grasp.position, grasp.rotation, float(grasp.width),
                    place_pose=DEFAULT_PLACE_POSE)
            except GraspRefused as err:
                return False, f'grasp refused: {err}'
            finally:    # the real driver plans every grasp before it moves: cell time
                self.planning_seconds += time.perf_counter() - start
        try:
            outcome = execute_grasp(self.cell, grasp.kind, grasp.position, grasp.rotation,
                                    float(grasp.width), None, params=params, rng=rng)
        except (ValueError, pybullet.error) as err:
            return False, f'grasp refused: {err}'
        self.last_grasp = outcome
        return bool(outcome.success), str(outcome.message)

    def push(self, push) -> tuple[bool, str]:
        import pybullet
        self.last_push = None
        try:
            outcome = self.cell.execute_push(push.start, push.end)
        except (ValueError, pybullet.error) as err:
            return False, f'push refused: {err}'
        self.last_push = outcome
        if outcome.arm:
            self.scene = None   # the arm moved: the driver publishes a new frame
        return bool(outcome.success), str(outcome.message)

    def scene_after_push(self):
        return self.current_scene()

    @staticmethod
    def centroids(scene) -> list:
        return [list(c) for _, c in StudyIO.object_centroids(scene)]

    @staticmethod
    def object_centroids(scene) -> list:
        return [(int(o.id), tuple(float(v) for v in o.centroid)) for o in scene]

    @staticmethod
    def target_points(scene, object_id: int):
        """The object's points as the ObjectCluster carries them (float32)."""
        objects = [o for o in scene if int(o.id) == object_id] or list(scene)
        return np.concatenate([np.asarray(o.points, dtype=np.float32).astype(np.float64)
                               for o in objects]) if objects else np.zeros((0, 3))

    @staticmethod
    def push_ends(push) -> tuple:
        return tuple(push.start), tuple(push.end), int(push.object_id)


def quality_node_params():
    """grasp_quality_node's default evaluation settings."""
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    return GraspQualityNodeParams().quality_params()


def object_data(obj, with_points: bool = True):
    """An ObjectData of a segmented object as the ObjectCluster message carries it:
    centroid float64, footprint and height float32, points float32 (decoded to float64)."""
    from push_core.scene_check import ObjectData
    points = np.asarray(obj.points, dtype=np.float32).astype(np.float64)
    return ObjectData(id=int(obj.id), centroid=np.asarray(obj.centroid, dtype=np.float64),
                      footprint=np.asarray(obj.footprint, dtype=np.float32).astype(np.float64),
                      height=float(np.float32(obj.height)), num_points=len(points),
                      points=points if with_points else None)


def _scene_data(objects: list):
    from push_core.scene_check import SceneData
    return SceneData(tuple(objects), 'bin', 0)


def run_cycle(io: StudyIO, params, on_step=None) -> tuple:
    """The cell cycle on ``io``'s heap until it stops; (stop reason, CycleCounters).

    Before each step :func:`push_cell.cycle.stop_reason` is checked on the latest
    frame's scene (an empty bin is an observed one); then :func:`push_cell.step.
    cycle_step` runs. ``on_step(result, counters)`` (optional) is called after each
    executed step, before the next stop check (it may count more, e.g. an ejection).
    A step that finds nothing to do, or a refused scene, ends the cycle too.
    """
    from push_cell.cycle import CycleCounters, stop_reason
    from push_cell.step import cycle_step, MissedGrasps, NothingToDo
    counters, misses = CycleCounters(), MissedGrasps()
    try:
        while True:
            scene = io.current_scene()
            why = stop_reason(counters, len(scene), params.max_actions,
                              params.max_consecutive_failures)
            if why is not None:
                return why, counters
            result = cycle_step(io, scene, params, counters, misses)
            if on_step is not None:
                on_step(result, counters)
    except NothingToDo as done:
        return str(done), counters
    except StudyStepError as err:
        return f'stopped: {err}', counters


def run_mode(cell, scenario, mode: str, config: StudyConfig, overrides: dict = None
             ) -> dict:
    """The cycle of ``mode`` on the scenario's heap (restored first); one record."""
    params = cycle_params_of(mode, **(overrides or {}))
    start = time.perf_counter()
    cell.restore(scenario.state)
    io = StudyIO(cell, scenario.seed, scenario.state.bin_size)
    why, c = run_cycle(io, params)
    return {'heap_id': scenario.heap_id, 'seed': scenario.seed, 'mode': mode,
            'objects_start': len(scenario.state.objects), 'picks': c.picks,
            'pushes': c.pushes, 'pushes_without_motion': c.pushes_without_motion,
            'pushes_without_contact': c.pushes_without_contact,
            'grasp_failures': c.grasp_failures, 'failures': c.failures,
            'actions': c.actions, 'objects_left': len(cell.bodies), 'stop_reason': why,
            'q_overall_start': float(scenario.quality.overall),
            'seconds': round(time.perf_counter() - start, 3), 'error': ''}


def run_heap_task(task: dict, modes: list, overrides: dict = None) -> list:
    """Algorithm 1 for heap ``task`` (HeapTask dict), then every mode; records.

    An exception in a mode is recorded in its ``error`` (that heap is left out of the
    summary) rather than raised.
    """
    from push_experiment.dataset import generate_scenario
    from push_experiment.runner import _process_world
    config = StudyConfig()
    world = _process_world(config)
    start = time.perf_counter()
    scenario, _ = generate_scenario(task['heap_id'], task['seed'], config, world.cell)
    if scenario is None:
        return []
    algorithm1 = time.perf_counter() - start
    records = []
    for mode in modes:
        try:
            records.append(run_mode(world.cell, scenario, mode, config, overrides))
        except Exception as err:  # noqa: B902 - one bad heap must not end a long study
            records.append({'heap_id': task['heap_id'], 'seed': task['seed'], 'mode': mode,
                            'error': f'{type(err).__name__}: {err}'})
    for r in records:
        r['algorithm1_seconds'] = round(algorithm1, 3)
    return records


def run_study(n_heaps: int, seed: int, modes: list, workers: int = 1,
              first: int = 0, progress=None, overrides: dict = None) -> list:
    """Records of heaps ``first .. first + n_heaps - 1`` (sorted by heap, then mode order).

    ``overrides``: CycleParams values for every mode (default: none, the node's defaults).
    """
    from push_experiment.runner import heap_tasks
    overrides = dict(overrides or {})
    for mode in modes:
        cycle_params_of(mode, **overrides)  # refuse a bad mode before any heap runs
    tasks = [t.to_dict() for t in heap_tasks(n_heaps, seed, first)]
    results = []
    if workers <= 1 or len(tasks) <= 1:
        for t in tasks:
            results.append(run_heap_task(t, list(modes), overrides))
            if progress:
                progress(results[-1])
    else:
        ctx = multiprocessing.get_context('spawn')
        with ctx.Pool(min(workers, len(tasks))) as pool:
            for records in pool.imap_unordered(_pool_call, [(t, list(modes), overrides)
                                                            for t in tasks]):
                results.append(records)
                if progress:
                    progress(records)
    order = {m: i for i, m in enumerate(modes)}
    flat = [r for records in results for r in records]
    return sorted(flat, key=lambda r: (int(r['heap_id']), order[r['mode']]))


def _pool_call(args: tuple) -> list:
    return run_heap_task(*args)


def write_outputs(records: list, modes: list, out: str, argv: list, seed: int,
                  overrides: dict = None, source: dict = None) -> dict:
    """heaps.csv, summary.json and config.json in ``out``; returns the summary.

    ``source``: ``cli.source_version()`` taken when the run started (default: now).
    """
    from push_experiment.cli import source_version
    from push_experiment.cycle_summary import BOOTSTRAP_SEED, RESAMPLES, summarize
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'heaps.csv'), 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=RECORD_COLUMNS + ('algorithm1_seconds',),
                                extrasaction='ignore')
        writer.writeheader()
        writer.writerows(records)
    summary = summarize(records, modes)
    with open(os.path.join(out, 'summary.json'), 'w') as f:
        json.dump(summary, f, indent=1)
        f.write('\n')
    config = {'command': ' '.join(['python -m push_experiment.cell_cycle_study'] + argv),
              'source': source or source_version(),
              'seeds': {'master': seed, 'heap': 'SeedSequence(master, spawn_key=(i,))',
                        'bootstrap': BOOTSTRAP_SEED, 'quality': QUALITY_SEED,
                        'streams': {'camera': CAMERA_STREAM, 'planner': PLANNER_STREAM,
                                    'grasp': GRASP_STREAM}},
              'modes': list(modes), 'study_config': StudyConfig().to_dict(),
              'cycle_params': {m: asdict(cycle_params_of(m, **(overrides or {})))
                               for m in modes},
              'scan_multiplier': SCAN_MULTIPLIER, 'bootstrap_resamples': RESAMPLES,
              'grasp_execution_noise': {'position': GRASP_POSITION_NOISE,
                                        'rotation': GRASP_ROTATION_NOISE}}
    with open(os.path.join(out, 'config.json'), 'w') as f:
        json.dump(config, f, indent=1)
        f.write('\n')
    return summary


def add_run_arguments(parser, seed: int, modes: tuple) -> None:
    """The options every cycle study has: --seed, --modes, --workers, --out."""
    parser.add_argument('--seed', type=int, default=seed,
                        help=f'master seed (default {seed})')
    parser.add_argument('--modes', nargs='+', default=list(modes),
                        help='grasp_only (the reference, always run), threshold:<policy>, '
                             'value:<policy>')
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--out', required=True)


def modes_of(names: list) -> list:
    """``grasp_only`` (the reference) first, then the other modes once each, in order."""
    return ['grasp_only'] + [m for m in dict.fromkeys(names) if m != 'grasp_only']


def main(argv=None) -> int:
    """Command line (see the module docstring); exit 2 on bad arguments."""
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog='python -m push_experiment.cell_cycle_study',
                                description=__doc__.splitlines()[0])
    p.add_argument('--heaps', type=int, required=True)
    p.add_argument('--first', type=int, default=0, help='first heap index')
    p.add_argument('--max-actions', type=int, default=None,
                   help="the cycle's max_actions (default: CycleParams' default)")
    add_run_arguments(p, 12, MODES_DEFAULT)
    args = p.parse_args(argv)
    modes = modes_of(args.modes)
    overrides = {} if args.max_actions is None else {'max_actions': args.max_actions}
    try:
        for mode in modes:
            cycle_params_of(mode, **overrides)
        if args.heaps < 1 or args.workers < 1 or args.seed < 0 or args.first < 0:
            raise ValueError(f'expected --heaps >= 1, --workers >= 1, --seed >= 0 and '
                             f'--first >= 0, got {args.heaps}, {args.workers}, {args.seed}, '
                             f'{args.first}')
    except ValueError as err:
        print(f'cell_cycle_study: error: {err}', file=sys.stderr)
        return 2

    def progress(records):
        for r in records:
            print(json.dumps({k: r.get(k) for k in RECORD_COLUMNS}), file=sys.stderr,
                  flush=True)

    from push_experiment.cli import source_version
    source = source_version()       # the code that runs, not what is checked out at the end
    records = run_study(args.heaps, args.seed, modes, args.workers, args.first, progress,
                        overrides)
    summary = write_outputs(records, modes, args.out, argv, args.seed, overrides, source)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
