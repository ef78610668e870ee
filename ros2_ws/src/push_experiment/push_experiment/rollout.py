"""Rollouts: every policy on the same saved heap, measured with ground-truth quality.

For each scenario (``dataset.generate_scenario``) and each policy: restore the saved
heap exactly, build the planner's scene (``input='state'``: ground-truth meshes and
centres of mass; ``input='cloud'``: render the simulated depth cloud from the heap's
sampled camera pose, segment it with ``push_perception.pipeline.segment_cloud`` and
plan on the segmented objects), plan one push (timed), execute it on the simulated
YuMi (``SimCell.execute_push``: IK along the line, physical fingers, settle), and
compute the four metrics of Section IV from the ground truth before and after.

A policy that finds no push, or a push the arm refuses, leaves the heap unchanged:
its row has ``planned`` or ``executed`` false, the reason in ``message``, NaN push
coordinates, after = before and all gains 0 (the paper's policies either push or
report that they cannot; the gain of doing nothing is zero).
"""

from dataclasses import replace
import time
import zlib

import numpy as np

from push_experiment.config import StudyConfig
from push_experiment.dataset import generate_scenario, Scenario
from push_experiment.quality import evaluate_state_quality, push_metrics, separation

ROLLOUT_COLUMNS = (
    'heap_id', 'seed', 'n_objects', 'policy', 'input',
    'separation_gain', 'parallel_jaw_gain', 'suction_gain', 'overall_gain',
    'q_parallel_jaw_before', 'q_parallel_jaw_after', 'q_suction_before', 'q_suction_after',
    'q_overall_before', 'q_overall_after', 'separation_before', 'separation_after',
    'push_start_x', 'push_start_y', 'push_start_z', 'push_end_x', 'push_end_y', 'push_end_z',
    'plan_time_ms', 'planned', 'executed', 'target_id', 'n_segmented', 'n_objects_after',
    'attempt', 'stop_reason', 'message')


class StudyWorld:
    """One simulated cell per process (its own pybullet DIRECT clients).

    Parameters
    ----------
    config : StudyConfig, optional
        Its push and joint speeds set the cell's ``CellLayout``.
    """

    def __init__(self, config: StudyConfig | None = None) -> None:
        from yumi_motion.cell_layout import CellLayout
        from push_sim.objects import ObjectParams
        from push_sim.sim_cell import SimCell, SimConfig
        config = config or StudyConfig()
        # The driver's default workspace is the planner's bound (CellLayout): speeds only.
        layout = replace(CellLayout(), push_speed=config.push_speed,
                         approach_speed=config.approach_speed,
                         joint_speed_scale=config.joint_speed_scale)
        weights = dict(ObjectParams().kind_weights)
        for kind in config.excluded_kinds:
            weights.pop(kind, None)
        self.key = config.sim_key()
        self.cell = SimCell(SimConfig(layout=layout, objects=ObjectParams(kind_weights=weights)))

    def close(self) -> None:
        """Disconnect the cell's clients."""
        self.cell.close()


def policy_key(policy: str) -> int:
    """Stable integer of a policy name (seeds its generator independently of the list)."""
    return zlib.crc32(policy.encode())


def planner_config(config: StudyConfig, seed: int):
    """The push_planner settings of the study."""
    from push_planner.scene import PlannerConfig
    return PlannerConfig(push_length=config.push_length, seed=int(seed))


def scene_from_ground_truth(objects: list, bin_size):
    """Planner scene of ground-truth objects (meshes, centres of mass), bin frame."""
    from push_planner.scene import BinGeometry, Scene, SceneObject
    scene_objects = [SceneObject(id=o.id, centroid=o.com, footprint=o.footprint,
                                 height=o.height, mesh=o.mesh) for o in objects]
    return Scene(tuple(scene_objects), BinGeometry(tuple(bin_size)))


def render_points(cell, camera_pose: tuple, config: StudyConfig, key) -> np.ndarray:
    """Noisy organised cloud (h, w, 3) float32 from ``camera_pose``, sensor frame."""
    from push_sim import camera
    width, height = config.render_size
    params = replace(cell.config.camera, sensor_to_bin=tuple(camera_pose), width=width,
                     height=height)
    points, _ = camera.render_cloud(cell.client, params, np.random.default_rng(key))
    return points


def scene_from_cloud(points: np.ndarray, camera_pose: tuple, bin_size) -> tuple:
    """Segment a sensor-frame cloud and build the planner scene of the segments.

    Returns
    -------
    scene : push_planner.scene.Scene or None
        None when no usable segment was found.
    n_segments : int
    """
    from push_perception.pipeline import segment_cloud, SegmentationConfig
    from push_planner.scene import BinGeometry, Scene, SceneObject
    segments = segment_cloud(points, SegmentationConfig(bin_size=tuple(bin_size),
                                                        sensor_to_bin=tuple(camera_pose)))
    objects = []
    for seg in segments:
        try:
            objects.append(SceneObject(id=seg.id, centroid=seg.centroid,
                                       footprint=seg.footprint, height=seg.height,
                                       points=np.asarray(seg.points, dtype=np.float64)))
        except ValueError:
            continue            # degenerate footprint (a sliver of points): not plannable
    if not objects:
        return None, len(segments)
    return Scene(tuple(objects), BinGeometry(tuple(bin_size))), len(segments)


def plan(scene, policy: str, config: StudyConfig, rng: np.random.Generator) -> tuple:
    """Plan one push; returns (PushPlan or None, reason, milliseconds)."""
    from push_planner.policies import plan_push, PushPlan
    start = time.perf_counter()
    result = plan_push(scene, policy, planner_config(config, 0), rng)
    ms = (time.perf_counter() - start) * 1e3
    if isinstance(result, PushPlan):
        return result, '', ms
    return None, str(result.reason), ms


def _quality_columns(before, after) -> dict:
    return {'q_parallel_jaw_before': before.parallel_jaw, 'q_parallel_jaw_after':
            after.parallel_jaw, 'q_suction_before': before.suction,
            'q_suction_after': after.suction, 'q_overall_before': before.overall,
            'q_overall_after': after.overall}


def rollout_policy(cell, scenario: Scenario, policy: str, config: StudyConfig,
                   planning_scene, n_segmented: int, before_objects: list,
                   after_states: dict | None = None) -> dict:
    """Restore the scenario, plan and execute one push of ``policy``, measure it.

    Parameters
    ----------
    after_states : dict, optional
        When given, ``after_states[policy]`` is set to the heap after an executed push
        (:func:`push_experiment.states.compact_after`), or None when nothing moved.

    Returns
    -------
    dict
        One row with the keys of :data:`ROLLOUT_COLUMNS`.
    """
    cell.restore(scenario.state)
    key = policy_key(policy)
    rng = np.random.default_rng([scenario.seed, key])
    push, reason, ms = (None, 'no segmented objects', 0.0) if planning_scene is None else \
        plan(planning_scene, policy, config, rng)
    executed, message = False, reason
    if push is not None:
        outcome = cell.execute_push(push.start, push.end)
        executed, message = bool(outcome.success), str(outcome.message)
    if after_states is not None:
        from push_experiment.states import compact_after
        after_states[policy] = compact_after(scenario.state, cell.state()) if executed else None
    after_objects, after, gains = measure_after(cell, scenario, config, before_objects,
                                                executed)
    nan3 = [np.nan] * 3
    start = push.start.tolist() if push is not None else nan3
    end = push.end.tolist() if push is not None else nan3
    row = {'heap_id': scenario.heap_id, 'seed': scenario.seed,
           'n_objects': len(scenario.state.objects), 'policy': policy, 'input': config.input,
           **gains, **_quality_columns(scenario.quality, after),
           'separation_before': separation(before_objects, scenario.state.bin_size),
           'separation_after': separation(after_objects, scenario.state.bin_size),
           'push_start_x': start[0], 'push_start_y': start[1], 'push_start_z': start[2],
           'push_end_x': end[0], 'push_end_y': end[1], 'push_end_z': end[2],
           'plan_time_ms': ms, 'planned': push is not None, 'executed': executed,
           'target_id': push.object_id if push is not None else -1,
           'n_segmented': n_segmented, 'n_objects_after': len(after_objects),
           'attempt': scenario.attempt, 'stop_reason': scenario.stop_reason,
           'message': message}
    return {k: _plain(row[k]) for k in ROLLOUT_COLUMNS}


def measure_after(cell, scenario: Scenario, config: StudyConfig, before_objects: list,
                  executed: bool) -> tuple:
    """(after objects, after GraspQuality, the four gains of ``push_metrics``) of the
    cell's heap after a push; an unexecuted push left the heap as it was (gains 0)."""
    if executed:
        after_objects = cell.ground_truth(with_touches=False)
        after = evaluate_state_quality(cell, config, scenario.quality_key)
    else:
        after_objects, after = before_objects, scenario.quality
    gains = push_metrics(before_objects, after_objects, scenario.quality, after,
                         scenario.state.bin_size)
    return after_objects, after, gains


def _plain(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


def planning_scene_of(cell, scenario: Scenario, config: StudyConfig, before_objects: list
                      ) -> tuple:
    """The scene the policies see: (scene or None, number of segments or objects)."""
    bin_size = scenario.state.bin_size
    if config.input == 'state':
        try:
            return scene_from_ground_truth(before_objects, bin_size), len(before_objects)
        except ValueError:
            # An object resting on a wall top is outside what the planner accepts.
            return None, len(before_objects)
    points = render_points(cell, scenario.camera_pose, config, [scenario.seed, 2])
    return scene_from_cloud(points, scenario.camera_pose, bin_size)


def run_heap(task, config: StudyConfig, world: StudyWorld, stored: dict | None = None
             ) -> dict:
    """Algorithm 1 then every policy on the saved heap (``runner.run_task``'s core).

    Parameters
    ----------
    stored : dict, optional
        A line of a heaps file (:mod:`push_experiment.states`): its ``scenario`` (None
        for a heap Algorithm 1 discarded) and ``attempts`` replace Algorithm 1, so the
        drops are not simulated again. When the file's quality settings differ from
        ``config``'s (``states.quality_settings``) the saved heap's Q is re-evaluated
        with ``config`` and the same key (a re-scoring); else the saved Q is used.

    Returns
    -------
    dict
        ``ok``, ``reason``, ``rows`` (one per policy, in ``config.policies`` order),
        ``scenario`` (``Scenario.to_dict()`` or None), ``attempts``,
        ``after_states`` ({policy: compact after state or None}) and ``noise_floor``
        (``states.noise_floor_qualities``: Q_o* of the unchanged heap, the study's
        evaluation then independent re-evaluations; evaluated after the rollouts, so
        the rows are what they were without it).
    """
    cell = world.cell
    if stored is None:
        scenario, attempts = generate_scenario(task.heap_id, task.seed, config, cell)
    else:
        from push_experiment.states import scenario_of
        scenario, attempts = scenario_of(stored, config, cell)
    if scenario is None:
        return {'ok': False, 'reason': 'every attempt was discarded (heap cleared or too '
                'many grasps)', 'rows': [], 'scenario': None, 'attempts': attempts,
                'after_states': {}}
    cell.restore(scenario.state)
    before_objects = cell.ground_truth(with_touches=False)
    scene, n_seen = planning_scene_of(cell, scenario, config, before_objects)
    after_states = {}
    rows = [rollout_policy(cell, scenario, p, config, scene, n_seen, before_objects,
                           after_states) for p in config.policies]
    from push_experiment.states import noise_floor_qualities
    return {'ok': True, 'reason': '', 'rows': rows, 'scenario': scenario.to_dict(),
            'attempts': attempts, 'after_states': after_states,
            'noise_floor': noise_floor_qualities(cell, scenario, config)}
