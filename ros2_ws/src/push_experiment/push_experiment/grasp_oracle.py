"""Grasp oracle: of the grasps the observed model proposes, which would have succeeded?

    python -m push_experiment.grasp_oracle --rounds 60 --seed 2426 --workers 1 --out DIR

The ceiling of grasping alone on ``pile_<n>`` scenes (issue 26's target) against what
the model chooses. For every state, the cell's view is observed once (the sim PhoXi
frame and segmentation of :class:`push_experiment.cell_cycle_study.StudyIO`) and
evaluated as ``/evaluate_grasps`` does for ``grasp_only`` (``StudyIO.evaluate``,
``include_zero_quality``: the model's top-1 is the grasp the cycle takes,
``push_cell.step.best_grasp_index``). The same library calls are then opened up
(:func:`observed_candidates`: ``grasp_quality.evaluate.evaluate_observed_points`` step by
step, the same seeds; each object's best candidate per gripper must be the grasp the
evaluation reported, or the state is refused) to list every candidate the sampler
produced, with its predicted quality (robust quality through the calibration map; 0 for
a candidate not refined), the model's collision verdict at the nominal pose
(``model_free``) and its unperturbed success (``nominal``).

Candidates within the tilt limit and stroke (``grasp_quality.evaluate.within_limits``),
per object and gripper: the ``--top`` best by (predicted quality, model_free, nominal,
sample order: the model's own order of zero-quality grasps) and a seeded random
``--random`` of the rest (``weight`` = how many of the rest each stands for). Each is
executed from the same state rebuilt exactly (``clutter_scenes.load_round``: the same
objects and poses, no stepping) with ``push_sim.grasp_execution.execute_grasp``, the
cell's execution error (``config.CELL_GRASP_ERROR``) seeded per candidate and no
target object (whatever rises with the gripper counts, as in the cycle). The model's
top-1 is executed a second time at the end of its state with the same seed
(``repeat_same``: the rebuild gives the same outcome).

States: ``start`` (the round's scene as dropped, :func:`clutter_scenes.generate_round`,
round seeds :func:`push_experiment.clutter_removal.round_seed`) and, with ``--states
start after_first``, the heap after ``grasp_only``'s first grasp (the model's top-1
with the cycle's own execution seed, then the heap settled: picked or not), observed
with the cycle's second camera frame.

Outputs in ``--out``: ``candidates.csv`` (:data:`COLUMNS`, one row per executed
candidate), ``states.csv`` (:data:`STATE_COLUMNS`), ``summary.json``
(:func:`summarize`) and ``config.json``.
"""

import argparse
import contextlib
import csv
from dataclasses import dataclass, replace
import json
import math
import multiprocessing
import os
import sys
import time

import numpy as np
from push_experiment.config import CELL_GRASP_ERROR

#: Seed streams below a state's key: candidate selection, candidate execution, the
#: oracle grasp's repeats.
SELECT_STREAM, EXECUTE_STREAM, ORACLE_STREAM = 11, 12, 13
STAGES = ('start', 'after_first')
GRIPPERS = ('parallel_jaw', 'suction')
#: Predicted-quality bins of the summary: exactly 0, then (0, 0.1], ..., (0.9, 1.0].
BIN_EDGES = tuple(round(0.1 * k, 1) for k in range(11))
COLUMNS = ('state', 'round_id', 'seed', 'stage', 'cluster', 'true_object', 'shape',
           'gripper', 'candidate', 'predicted_quality', 'robust_quality', 'model_free',
           'nominal', 'model_rank', 'top1', 'selection', 'weight', 'success', 'failure',
           'picked_object', 'touched_object', 'phase', 'rise')
STATE_COLUMNS = ('state', 'round_id', 'seed', 'stage', 'objects', 'shapes', 'clusters',
                 'cluster_objects', 'q_overall', 'top1_gripper', 'top1_quality',
                 'candidates', 'within_limits', 'executed', 'repeat_same', 'oracle_repeats',
                 'oracle_repeat_successes', 'first_picked', 'wall_seconds', 'error')


@dataclass(frozen=True)
class ObjectCandidates:
    """Every candidate of one observed object and gripper, in the sampler's order.

    ``robust`` is the model's robust quality (0 when not refined), ``predicted`` the
    same through the gripper's calibration map, or for the jaws with ``jaw_rerank`` the
    trees' probability (what /evaluate_grasps reports).
    """

    object_id: int
    kind: str
    positions: np.ndarray
    frames: np.ndarray
    widths: np.ndarray
    robust: np.ndarray
    predicted: np.ndarray
    free: np.ndarray
    nominal: np.ndarray
    within: np.ndarray

    def __len__(self):
        return len(self.widths)


def observed_objects(scene) -> list:
    """ObservedObjects of a segmented scene as ``StudyIO.evaluate`` builds them (the
    message's float32 rounding)."""
    from grasp_quality.scene import ObservedObject
    from push_experiment.cell_cycle_study import object_data
    data = [object_data(o) for o in scene]
    return [ObservedObject(d.points, d.id, footprint=d.footprint,
                           height=d.height if d.height > 0.0 else None) for d in data]


def observed_candidates(objects: list, bin_size, params, rng: np.random.Generator) -> list:
    """ObjectCandidates of both grippers for every object: the steps of
    ``grasp_quality.evaluate.evaluate_observed_points`` with its streams, so the
    candidates and qualities are exactly those the evaluation ranks."""
    from grasp_quality import observed
    from grasp_quality.calibration import calibrated, IDENTITY_MAP
    from grasp_quality.evaluate import (observed_object_grasps, reranked_jaw_quality,
                                        within_limits)
    from grasp_quality.heightmap import HeightMap
    from grasp_quality.scene import MIN_OBJECT_POINTS
    from push_core.validation import check_points
    p = params
    points = [check_points(o.points, f'points of object {int(o.object_id)}',
                           min_count=MIN_OBJECT_POINTS) for o in objects]
    hm = HeightMap(points, None, bin_size, p.heightmap)
    masses, coms = hm.mass_properties(len(points), p.density)
    out = []
    for k, (obj, stream) in enumerate(zip(objects, rng.spawn(len(objects)))):
        given = masses[k] if obj.mass is None else float(obj.mass)
        mass = max(given, 1e-6)
        jaw, q_jaw, free_jaw, cup, q_cup, free_cup = observed_object_grasps(
            hm, k, mass, coms[k], p, stream)
        nom_jaw = observed.jaw_nominal_success(hm, k, jaw, p.jaw, p.friction)
        nom_cup = observed.suction_nominal_success(hm, k, cup, coms[k], mass, p.suction,
                                                   p.friction)
        # With jaw_rerank the jaws' refined candidates are rated by the trees (no map).
        jaw_rated, jaw_knots = q_jaw, p.jaw_calibration
        if p.jaw_rerank:
            jaw_rated = reranked_jaw_quality(hm, k, jaw, q_jaw, p, given, coms[k])
            jaw_knots = IDENTITY_MAP
        for kind, c, q, rated, free, nominal, knots in (
                ('parallel_jaw', jaw, q_jaw, jaw_rated, free_jaw, nom_jaw, jaw_knots),
                ('suction', cup, q_cup, q_cup, free_cup, nom_cup, p.suction_calibration)):
            q = np.asarray(q, dtype=np.float64)
            out.append(ObjectCandidates(
                int(obj.object_id), kind, c.positions, c.frames, c.widths, q,
                np.asarray(calibrated(np.asarray(rated, dtype=np.float64), *knots),
                           dtype=np.float64).reshape(-1),
                np.asarray(free, dtype=bool), np.asarray(nominal, dtype=bool),
                within_limits(kind, c.frames, c.widths, p)))
    return out


@contextlib.contextmanager
def suction_cone(params, cone: float | None):
    """``params`` (grasp_quality's QualityParams) with the suction approach cone at
    ``cone`` deg from vertical, the one tilt limit (``push_core.gripper.MAX_APPROACH_TILT``)
    raised to it in this process until the block ends; ``cone`` None: ``params`` as given.

    A what-if for checks (``scripts/tilt_cone_check.py``, ``scripts/demo_ceiling.py``): the
    sim executes any approach, the real path refuses more than the limit.
    """
    if cone is None:
        yield params
        return
    import push_core.gripper as gripper
    from push_experiment.grasp_calibration import with_suction_cone
    limit = gripper.MAX_APPROACH_TILT
    gripper.MAX_APPROACH_TILT = max(limit, math.radians(cone))
    try:
        yield with_suction_cone(params, cone)
    finally:
        gripper.MAX_APPROACH_TILT = limit


def model_order(c: ObjectCandidates) -> np.ndarray:
    """Indices of ``c`` best first: predicted quality, then collision-free, then the
    unperturbed success, then sample order (how the model orders its zero-quality
    grasps, ``grasp_quality.evaluate.zero_quality_grasp``)."""
    n = len(c)
    return np.lexsort((np.arange(n), ~c.nominal, ~c.free, -c.predicted))


def select(c: ObjectCandidates, top: int, n_random: int, rng: np.random.Generator
           ) -> list:
    """[(index, 'top' | 'random', weight)]: the ``top`` best within the limits
    (:func:`model_order`), then ``n_random`` of the rest drawn without replacement, each
    standing for len(rest) / drawn of them."""
    order = [int(i) for i in model_order(c) if c.within[i]]
    chosen = [(i, 'top', 1.0) for i in order[:top]]
    rest = np.array(order[top:], dtype=np.int64)
    if len(rest) and n_random > 0:
        drawn = np.sort(rng.choice(rest, size=min(n_random, len(rest)), replace=False))
        chosen += [(int(i), 'random', len(rest) / len(drawn)) for i in drawn]
    return chosen


def match_reported(cands: list, grasps) -> dict:
    """{(object id, kind, index): rank} of every grasp the evaluation reported, found
    among the candidates by pose and width.

    Raises
    ------
    ValueError
        A reported grasp that is no candidate, or whose quality differs: the candidate
        listing no longer follows the evaluation.
    """
    by_key = {(c.object_id, c.kind): c for c in cands}
    out = {}
    for rank, g in enumerate(grasps):
        c = by_key.get((int(g.object_id), g.kind))
        hit = np.array([], dtype=np.int64) if c is None else np.flatnonzero(
            np.all(np.abs(c.positions - g.position) < 1e-12, axis=1)
            & np.all(np.abs(c.frames - g.rotation).reshape(len(c), -1) < 1e-12, axis=1))
        if len(hit) == 0 or abs(float(c.predicted[hit[0]]) - float(g.quality)) > 1e-9:
            raise ValueError(f'expected reported grasp {rank} ({g.kind} on object '
                             f'{g.object_id}, quality {g.quality:.4f}) among the listed '
                             f'candidates, got no match')
        out[(int(g.object_id), g.kind, int(hit[0]))] = rank
    return out


def cluster_objects(scene, points, bodies, cell) -> dict:
    """{cluster id: heap object id (-1: none)}: the object most of the cluster's points
    were rendered from (nearest pixel of the frame, bin frame)."""
    from push_core.frames import matrix_from_quaternion
    from scipy.spatial import cKDTree
    pose = np.asarray(cell.sensor_to_bin, dtype=np.float64)
    xyz = points.reshape(-1, 3).astype(np.float64) @ matrix_from_quaternion(pose[3:]).T
    xyz += pose[:3]
    ids = np.full(bodies.size, -1, dtype=np.int64)
    flat = bodies.reshape(-1)
    for obj_id, body in cell.bodies.items():
        ids[flat == body] = obj_id
    ok = np.isfinite(xyz).all(axis=1)
    tree, labels = cKDTree(xyz[ok]), ids[ok]
    out = {}
    for o in scene:
        _, near = tree.query(np.asarray(o.points, dtype=np.float64))
        votes = labels[near]
        votes = votes[votes >= 0]
        out[int(o.id)] = int(np.bincount(votes).argmax()) if len(votes) else -1
    return out


def shape_of(spec) -> str:
    """A short name of an object spec: 'urdf:<index>' or '<kind>:<size in mm>'."""
    kind = getattr(spec, 'kind', type(spec).__name__)
    if kind == 'urdf':
        return f'urdf:{int(spec.index):03d}'
    size = getattr(spec, 'size', None)
    return kind if size is None else f'{kind}:{1000 * float(size):.0f}'


def _execute(cell, scene, kind, position, rotation, width, key, settle=False):
    """The grasp from ``scene`` rebuilt, execution seed ``key``: its GraspOutcome, or
    the error of a refused grasp."""
    import pybullet
    from push_experiment import clutter_scenes
    from push_sim.grasp_execution import execute_grasp, GraspExecParams
    params = GraspExecParams(position_noise=CELL_GRASP_ERROR[0],
                             rotation_noise=CELL_GRASP_ERROR[1])
    rng = np.random.default_rng(key)
    clutter_scenes.load_round(cell, scene)
    try:
        return execute_grasp(cell, kind, position, rotation, float(width), None,
                             params=params, settle=settle, rng=rng)
    except (ValueError, pybullet.error) as err:   # refused, as StudyIO.grasp counts it
        return err


def _outcome_fields(out) -> dict:
    if isinstance(out, Exception):
        return {'success': 0, 'failure': 'refused', 'picked_object': -1,
                'touched_object': -1, 'phase': 'refused', 'rise': 0.0}
    touched = -1 if out.object_id is None else int(out.object_id)
    return {'success': int(out.success), 'failure': out.failure,
            'picked_object': touched if out.success else -1, 'touched_object': touched,
            'phase': out.phase, 'rise': round(float(out.rise), 5)}


def run_state(cell, scene, stage: str, frame: int, ids: list, top: int, n_random: int,
              oracle_repeats: int, key_index: int | None = None,
              keep: dict | None = None) -> tuple:
    """Observe ``scene`` once (camera frame ``frame`` of its seed), execute its selected
    candidates, each from the scene rebuilt; (state row, candidate rows).

    ``ids``: the round's object ids of ``scene``'s objects (in its order). The state's
    seed key is [round seed, ``key_index``] (None: the stage's index in :data:`STAGES`);
    row j was executed with [*key, EXECUTE_STREAM, j]. ``keep``, a dict, receives the
    state's ``cands`` (:func:`observed_candidates`) and ``key``.
    """
    from push_cell.step import best_grasp_index
    from push_experiment import clutter_scenes
    from push_experiment.cell_cycle_study import (CAMERA_STREAM, QUALITY_SEED,
                                                  SCAN_MULTIPLIER, StudyIO)
    from push_sim import camera
    start = time.perf_counter()
    key = [int(scene.seed), STAGES.index(stage) if key_index is None else int(key_index)]
    name = f'{scene.round_id}:{stage}'
    clutter_scenes.load_round(cell, scene)
    io = StudyIO(cell, scene.seed, cell.config.bin.size)
    io.frames = int(frame)
    seen = io.current_scene()
    points, bodies = camera.render_cloud(cell.client, io.camera, camera.scan_generators(
        [int(scene.seed), CAMERA_STREAM, int(frame)], SCAN_MULTIPLIER))
    truth = {c: (ids[o] if o >= 0 else -1)
             for c, o in cluster_objects(seen, points, bodies, cell).items()}
    shapes = {ids[i]: shape_of(source) for i, (source, _) in enumerate(scene.objects)}
    evaluation = io.evaluate(seen, include_zero_quality=True)
    top1 = (best_grasp_index(evaluation.qualities) if evaluation.grasps else None)
    params = replace(io.quality, include_zero_quality=True)
    cands = observed_candidates(observed_objects(seen), io.bin_size, params,
                                np.random.default_rng(QUALITY_SEED))
    reported = match_reported(cands, evaluation.grasps)
    if keep is not None:
        keep.update(cands=cands, key=key)
    base = {'state': name, 'round_id': scene.round_id, 'seed': scene.seed, 'stage': stage}
    rows, top1_row = [], None
    for g, c in enumerate(cands):
        chosen = select(c, top, n_random, np.random.default_rng([*key, SELECT_STREAM, g]))
        have = {i for i, _, _ in chosen}
        chosen += [(i, 'reported', 1.0) for (o, kind, i) in reported
                   if o == c.object_id and kind == c.kind and i not in have]
        for i, how, weight in chosen:
            rank = reported.get((c.object_id, c.kind, i), -1)
            exec_key = [*key, EXECUTE_STREAM, len(rows)]
            out = _execute(cell, scene, c.kind, c.positions[i], c.frames[i], c.widths[i],
                           exec_key)
            obj = truth.get(c.object_id, -1)
            row = {**base, 'cluster': c.object_id, 'true_object': obj,
                   'shape': shapes.get(obj, ''), 'gripper': c.kind, 'candidate': i,
                   'predicted_quality': round(float(c.predicted[i]), 6),
                   'robust_quality': round(float(c.robust[i]), 6),
                   'model_free': int(c.free[i]), 'nominal': int(c.nominal[i]),
                   'model_rank': rank, 'top1': int(top1 is not None and rank == top1),
                   'selection': how, 'weight': round(weight, 6), **_outcome_fields(out)}
            rows.append(row)
            if row['top1']:
                top1_row = (row, c, i, exec_key)
    repeat = ''
    if top1_row is not None:
        row, c, i, exec_key = top1_row
        again = _outcome_fields(_execute(cell, scene, c.kind, c.positions[i], c.frames[i],
                                         c.widths[i], exec_key))
        repeat = int(all(again[k] == row[k] for k in again))
    repeats, repeat_ok = oracle_check(cell, scene, cands, rows, key, oracle_repeats)
    state = {**base, 'objects': len(scene.objects),
             'shapes': ';'.join(f'{i}={s}' for i, s in shapes.items()),
             'clusters': len(seen),
             'cluster_objects': ';'.join(f'{c}>{o}' for c, o in sorted(truth.items())),
             'q_overall': round(float(evaluation.q_overall), 6),
             'top1_gripper': '' if top1 is None else evaluation.grasps[top1].kind,
             'top1_quality': '' if top1 is None else round(float(
                 evaluation.qualities[top1]), 6),
             'candidates': sum(len(c) for c in cands),
             'within_limits': sum(int(c.within.sum()) for c in cands),
             'executed': len(rows), 'repeat_same': repeat, 'oracle_repeats': repeats,
             'oracle_repeat_successes': repeat_ok, 'first_picked': '',
             'wall_seconds': round(time.perf_counter() - start, 3), 'error': ''}
    return state, rows, (None if top1 is None else evaluation.grasps[top1])


def oracle_pick(rows: list) -> int | None:
    """Index in ``rows`` of the oracle's grasp: among the successes, a model-free one
    first, then the best by predicted quality (first of equals); None without success."""
    best = None
    for j, r in enumerate(rows):
        if not r['success']:
            continue
        k = (r['model_free'], r['predicted_quality'])
        if best is None or k > best[0]:
            best = (k, j)
    return None if best is None else best[1]


def oracle_check(cell, scene, cands: list, rows: list, key: list, n: int) -> tuple:
    """(n, successes): the oracle's grasp (:func:`oracle_pick`) executed ``n`` more times
    with new execution seeds: how often the candidate found by one lucky draw works."""
    j = oracle_pick(rows)
    if j is None or n <= 0:
        return 0, 0
    r = rows[j]
    c = next(c for c in cands if c.object_id == r['cluster'] and c.kind == r['gripper'])
    i = int(r['candidate'])
    ok = sum(_outcome_fields(_execute(cell, scene, c.kind, c.positions[i], c.frames[i],
                                      c.widths[i], [*key, ORACLE_STREAM, t])
                             )['success'] for t in range(n))
    return n, int(ok)


def after_first(cell, scene, ids: list, grasp) -> tuple:
    """(scene, ids, picked) after ``grasp_only``'s first grasp on ``scene``: the cycle's
    execution seed, the heap settled, objects out of the bin removed; scene None when
    the bin is empty."""
    from push_experiment.cell_cycle_study import GRASP_STREAM
    scene, ids, out = after_grasp(cell, scene, ids, grasp.kind, grasp.position,
                                  grasp.rotation, grasp.width,
                                  [int(scene.seed), GRASP_STREAM, 0])
    return scene, ids, not isinstance(out, Exception) and bool(out.success)


def after_grasp(cell, scene, ids: list, kind, position, rotation, width, key) -> tuple:
    """(scene, ids, outcome) after a grasp executed from ``scene`` rebuilt with
    execution seed ``key``: the heap settled, objects out of the bin removed; scene None
    when the bin is empty; outcome as :func:`_execute` gives it."""
    from push_experiment import clutter_scenes
    from push_sim import heap
    out = _execute(cell, scene, kind, position, rotation, width, key, settle=True)
    cell.remove_escaped()
    left = sorted(cell.bodies)
    if not left:
        return None, [], out
    objects = [(cell.specs[i], heap.body_pose(cell.client, cell.bodies[i])) for i in left]
    return (clutter_scenes.RoundScene(scene.scene, scene.round_id, scene.seed,
                                      scene.friction, objects),
            [ids[i] for i in left], out)


def run_round_task(task: dict, stages: list, top: int, n_random: int,
                   oracle_repeats: int) -> tuple:
    """The round's scene and its states; (state rows, candidate rows). An exception in
    a state is recorded in its ``error`` (its candidates left out), not raised."""
    from push_experiment import clutter_scenes
    from push_experiment.config import StudyConfig
    from push_experiment.runner import _process_world
    cell = _process_world(StudyConfig()).cell
    scene = clutter_scenes.generate_round(cell, task['scene'], task['round_id'],
                                          task['seed'], task['kind'], task['n'])
    ids = list(range(len(scene.objects)))
    states, rows, top1 = [], [], None
    for frame, stage in enumerate(s for s in STAGES if s in stages):
        base = {'state': f"{task['round_id']}:{stage}", 'round_id': task['round_id'],
                'seed': task['seed'], 'stage': stage}
        if stage == 'after_first':
            if top1 is None:
                break
            scene, ids, picked = after_first(cell, scene, ids, top1)
            states[-1]['first_picked'] = int(picked)
            if scene is None:
                break
        try:
            state, found, top1 = run_state(cell, scene, stage, frame, ids, top, n_random,
                                           oracle_repeats)
        except Exception as err:  # noqa: B902 - recorded, the state is left out
            states.append({**base, 'error': f'{type(err).__name__}: {err}'})
            break
        states.append(state)
        rows += found
    return states, rows


def _pool_call(args: tuple) -> tuple:
    return run_round_task(*args)


def _auc(score: np.ndarray, label: np.ndarray) -> float | None:
    """Mann-Whitney AUC (ties count one half); None without both outcomes."""
    from scipy.stats import rankdata
    pos = int(label.sum())
    neg = len(label) - pos
    if pos == 0 or neg == 0:
        return None
    ranks = rankdata(score)
    return float((ranks[label].sum() - pos * (pos + 1) / 2) / (pos * neg))


def _rate(k, n):
    return None if n == 0 else round(k / n, 4)


def quality_bins(rows: list) -> list:
    """Success by predicted quality: exactly 0, then (0, 0.1], ..., (0.9, 1.0];
    ``weighted_rate`` weighs each row by ``weight`` (the candidates it stands for)."""
    q = np.array([float(r['predicted_quality']) for r in rows]).reshape(-1)
    s = np.array([int(r['success']) for r in rows], dtype=float).reshape(-1)
    w = np.array([float(r['weight']) for r in rows]).reshape(-1)
    index = np.where(q <= 0.0, 0, np.clip(np.ceil(q * 10 - 1e-9), 1, 10)).astype(int)
    out = []
    for b in range(11):
        m = index == b
        label = '0' if b == 0 else f'({BIN_EDGES[b - 1]}, {BIN_EDGES[b]}]'
        out.append({'bin': label, 'n': int(m.sum()), 'successes': int(s[m].sum()),
                    'success_rate': _rate(float(s[m].sum()), int(m.sum())),
                    'weighted_rate': (None if not m.any() else
                                      round(float((w[m] * s[m]).sum() / w[m].sum()), 4))})
    return out


def _state_metrics(groups: dict) -> dict:
    """Per-state rates over ``groups`` {state: rows}."""
    n = len(groups)
    anyok = free_ok = reported_ok = 0
    top1 = top1_ok = pos = pos_ok = 0
    aucs = []
    for rows in groups.values():
        s = np.array([bool(r['success']) for r in rows])
        anyok += bool(s.any())
        free_ok += any(r['success'] and r['model_free'] for r in rows)
        reported_ok += any(r['success'] and r['model_rank'] >= 0 for r in rows)
        for r in rows:
            if r['top1']:
                top1 += 1
                top1_ok += r['success']
                if r['predicted_quality'] > 0:
                    pos += 1
                    pos_ok += r['success']
        a = _auc(np.array([r['predicted_quality'] for r in rows]), s)
        if a is not None:
            aucs.append(a)
    return {'states': n, 'ceiling': _rate(anyok, n), 'oracle_model_free': _rate(free_ok, n),
            'oracle_reported': _rate(reported_ok, n),
            'model_top1': _rate(top1_ok, top1), 'model_top1_states': top1,
            'top1_quality_above_0': _rate(pos_ok, pos), 'top1_quality_above_0_states': pos,
            'auc_within_state': None if not aucs else round(float(np.mean(aucs)), 4),
            'auc_states': len(aucs)}


def _grouped(rows: list) -> dict:
    groups = {}
    for r in rows:
        groups.setdefault(r['state'], []).append(r)
    return groups


def untaken_objects(states: list, rows: list) -> dict:
    """Objects of each state no candidate picked: how many, which, and whether the
    segmentation gave them a cluster at all; shapes never picked in any state."""
    picked = {(r['state'], int(r['picked_object'])) for r in rows if r['success']}
    clustered = {(r['state'], int(r['true_object'])) for r in rows}
    missing, present, ever = [], {}, set()
    for s in states:
        for item in filter(None, str(s['shapes']).split(';')):
            oid, shape = item.split('=', 1)
            present.setdefault(shape, 0)
            present[shape] += 1
            if (s['state'], int(oid)) in picked:
                ever.add(shape)
                continue
            missing.append({'state': s['state'], 'object': int(oid), 'shape': shape,
                            'had_candidates': (s['state'], int(oid)) in clustered})
    kinds = {}
    for m in missing:
        kind = m['shape'].split(':')[0]
        kinds[kind] = kinds.get(kind, 0) + 1
    total = sum(present.values())
    return {'objects': total, 'untaken': len(missing), 'untaken_rate': _rate(len(missing),
                                                                             total),
            'untaken_without_candidates': sum(not m['had_candidates'] for m in missing),
            'untaken_by_kind': dict(sorted(kinds.items())),
            'shapes_never_taken': sorted(set(present) - ever), 'untaken_list': missing}


def summarize(states: list, rows: list) -> dict:
    """summary.json from the rows (see the module docstring); only states without error."""
    good = [s for s in states if not s.get('error')]
    names = {s['state'] for s in good}
    rows = [r for r in rows if r['state'] in names]
    groups = {s['state']: [] for s in good}
    groups.update(_grouped(rows))
    out = {'states': len(good), 'states_with_error': len(states) - len(good),
           'candidates_executed': len(rows), 'all': _state_metrics(groups),
           'by_stage': {}, 'by_gripper': {}, 'quality_bins': quality_bins(rows)}
    for stage in STAGES:
        sub = {k: v for k, v in groups.items() if k.endswith(':' + stage)}
        if sub:
            out['by_stage'][stage] = _state_metrics(sub)
    for kind in GRIPPERS:
        sub = [r for r in rows if r['gripper'] == kind]
        g = _state_metrics({k: [r for r in v if r['gripper'] == kind]
                            for k, v in groups.items()})
        g.pop('model_top1_states')
        w = np.array([r['weight'] for r in sub], dtype=float)
        s = np.array([r['success'] for r in sub], dtype=float)
        free = [r for r in sub if r['model_free']]
        hit = [r for r in sub if not r['model_free']]
        g.update({'candidates': len(sub), 'successes': int(s.sum()),
                  'success_rate': _rate(float(s.sum()), len(sub)),
                  'weighted_rate': None if not len(sub) else round(
                      float((w * s).sum() / w.sum()), 4),
                  'model_free_success_rate': _rate(sum(r['success'] for r in free),
                                                   len(free)),
                  'model_collides_success_rate': _rate(sum(r['success'] for r in hit),
                                                       len(hit)),
                  'model_collides_candidates': len(hit),
                  'failures': _counts(r['failure'] for r in sub if not r['success']),
                  'quality_bins': quality_bins(sub)})
        g['model_top1'] = _rate(sum(r['success'] for r in sub if r['top1']),
                                sum(r['top1'] for r in sub))
        out['by_gripper'][kind] = g
    first = [int(s['first_picked']) for s in good if s.get('first_picked') not in ('', None)]
    out['cycle_first_grasp'] = {'states': len(first), 'picked': sum(first),
                                'success_rate': _rate(sum(first), len(first))}
    top1_states = [s for s in good if s.get('top1_quality') not in ('', None)]
    out['top1_quality_0_states'] = sum(float(s['top1_quality']) <= 0.0 for s in top1_states)
    checks = [s for s in good if s.get('repeat_same') not in ('', None)]
    out['restore_check'] = {'states': len(checks),
                            'same_outcome': sum(int(s['repeat_same']) for s in checks)}
    n = sum(int(s['oracle_repeats']) for s in good)
    k = sum(int(s['oracle_repeat_successes']) for s in good)
    out['oracle_repeat'] = {'executions': n, 'successes': k, 'success_rate': _rate(k, n),
                            'states': sum(int(s['oracle_repeats']) > 0 for s in good)}
    out['objects'] = untaken_objects(good, rows)
    return out


def _counts(values) -> dict:
    out = {}
    for v in values:
        out[v] = out.get(v, 0) + 1
    return dict(sorted(out.items()))


def read_csv(path: str) -> list:
    """Rows of candidates.csv or states.csv with numbers parsed back."""
    ints = {'round_id', 'seed', 'cluster', 'true_object', 'candidate', 'model_free',
            'nominal', 'model_rank', 'top1', 'success', 'picked_object', 'touched_object',
            'objects', 'clusters', 'candidates', 'within_limits', 'executed',
            'oracle_repeats', 'oracle_repeat_successes'}
    floats = {'predicted_quality', 'robust_quality', 'weight', 'rise', 'q_overall',
              'wall_seconds'}
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if v != '' and k in ints:
                r[k] = int(v)
            elif v != '' and k in floats:
                r[k] = float(v)
    return rows


def _write_csv(path: str, rows: list, columns: tuple) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction='ignore')
        writer.writeheader()
        writer.writerows(rows)


def write_outputs(states: list, rows: list, out: str, run: dict, complete: bool) -> dict:
    """candidates.csv, states.csv, summary.json, config.json; the summary (computed from
    the CSVs as written, so it follows from the committed rows)."""
    os.makedirs(out, exist_ok=True)
    key = (lambda r: (int(r['round_id']), STAGES.index(r['stage'])))
    states = sorted(states, key=key)
    rows = sorted(rows, key=key)
    _write_csv(os.path.join(out, 'candidates.csv'), rows, COLUMNS)
    _write_csv(os.path.join(out, 'states.csv'), states, STATE_COLUMNS)
    summary = summarize(read_csv(os.path.join(out, 'states.csv')),
                        read_csv(os.path.join(out, 'candidates.csv')))
    for name, data in (('summary.json', summary),
                       ('config.json', {**run, 'complete': bool(complete)})):
        with open(os.path.join(out, name), 'w') as f:
            json.dump(data, f, indent=1)
            f.write('\n')
    return summary


def candidate_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """The options this module and :mod:`push_experiment.grasp_hindsight` share (which
    rounds, which candidates, workers, output)."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument('--scene', default='pile_5', help='pile_<n> or packed_<n> (default pile_5)')
    p.add_argument('--rounds', type=int, default=60)
    p.add_argument('--first', type=int, default=0, help='first round index (default 0)')
    p.add_argument('--seed', type=int, default=2426, help='master seed (default 2426)')
    p.add_argument('--top', type=int, default=6,
                   help='best candidates per object and gripper (default 6)')
    p.add_argument('--random', type=int, default=4,
                   help='random candidates of the rest per object and gripper (default 4)')
    p.add_argument('--oracle-repeats', type=int, default=3,
                   help="new execution seeds for each state's oracle grasp (default 3)")
    p.add_argument('--workers', type=int, default=1)
    p.add_argument('--out', required=True)
    return p


def check_candidate_args(args) -> None:
    """ValueError naming the first bad shared option; sets ``args.kind``, ``args.n``."""
    from push_experiment import clutter_scenes
    for name, value, least in (('--rounds', args.rounds, 1), ('--first', args.first, 0),
                               ('--seed', args.seed, 0), ('--top', args.top, 1),
                               ('--random', args.random, 0),
                               ('--oracle-repeats', args.oracle_repeats, 0),
                               ('--workers', args.workers, 1)):
        if value < least:
            raise ValueError(f'expected {name} >= {least}, got {value}')
    if args.seed == 26:
        raise ValueError('expected a master seed other than 26 (the committed '
                         'clutter_removal benchmark), got 26')
    args.kind, args.n = clutter_scenes.parse_scene_name(args.scene, 5)


def run_config(module: str, argv: list, args, states: list | None = None,
               stage: str = 'stage') -> dict:
    """config.json's run description (``states`` only when given; ``stage`` names a
    state's index in the seed keys)."""
    from push_experiment.cli import source_version
    from push_experiment.clutter_removal import machine
    run = {'command': ' '.join([f'python -m {module}'] + argv),
           'source': source_version(), 'machine': machine(), 'scene': args.scene,
           'rounds': args.rounds, 'first': args.first}
    if states is not None:
        run['states'] = states
    run.update({'top': args.top, 'random': args.random,
                'oracle_repeats': args.oracle_repeats, 'workers': args.workers,
                'seeds': {'master': args.seed,
                          'round': 'SeedSequence([master, crc32(scene)], spawn_key=(i,))',
                          'selection': f'[round seed, {stage}, {SELECT_STREAM}, group]',
                          'execution': f'[round seed, {stage}, {EXECUTE_STREAM}, row]',
                          'oracle_repeats': f'[round seed, {stage}, {ORACLE_STREAM}, '
                                            'repeat]'},
                'grasp_execution_noise': {'position': CELL_GRASP_ERROR[0],
                                          'rotation': CELL_GRASP_ERROR[1]}})
    return run


def round_tasks(args) -> list:
    """One task per round ``--first`` .. ``--first + --rounds - 1``, round seeds as
    ``clutter_removal``'s."""
    from push_experiment.clutter_removal import round_seed
    return [{'scene': args.scene, 'round_id': i, 'seed': round_seed(args.seed, args.scene, i),
             'kind': args.kind, 'n': args.n}
            for i in range(args.first, args.first + args.rounds)]


def run_jobs(call, jobs: list, workers: int):
    """Yield ``call(job)`` for every job, in ``workers`` spawned processes (in any
    order) or here; the pool is closed when the caller stops."""
    pool = None
    if workers > 1 and len(jobs) > 1:
        pool = multiprocessing.get_context('spawn').Pool(min(workers, len(jobs)))
        iterator = pool.imap_unordered(call, jobs)
    else:
        iterator = map(call, jobs)
    try:
        yield from iterator
    finally:
        if pool is not None:
            pool.close()
            pool.join()


def parse_args(argv: list):
    """The parsed arguments; ValueError naming the first bad one."""
    p = candidate_parser('python -m push_experiment.grasp_oracle', __doc__.splitlines()[0])
    p.add_argument('--states', nargs='+', default=list(STAGES), help=f'of {STAGES}')
    args = p.parse_args(argv)
    check_candidate_args(args)
    bad = [s for s in args.states if s not in STAGES]
    if bad or 'start' not in args.states:
        raise ValueError(f"expected --states from {STAGES} with 'start', got {args.states}")
    return args


def main(argv=None) -> int:
    """Command line (see the module docstring); exit 2 on bad arguments."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parse_args(argv)
    except ValueError as err:
        print(f'grasp_oracle: error: {err}', file=sys.stderr)
        return 2
    run = run_config('push_experiment.grasp_oracle', argv, args, states=args.states)
    jobs = [(t, list(args.states), args.top, args.random, args.oracle_repeats)
            for t in round_tasks(args)]
    states, rows = [], []
    start = time.perf_counter()
    for done, (s, r) in enumerate(run_jobs(_pool_call, jobs, args.workers), 1):
        states += s
        rows += r
        print(json.dumps({'round': s[0]['round_id'] if s else None, 'states': len(s),
                          'candidates': len(r),
                          'seconds': round(time.perf_counter() - start, 1)}),
              file=sys.stderr, flush=True)
        if done % 10 == 0:
            write_outputs(states, rows, args.out, run, False)
    run['wall_seconds'] = round(time.perf_counter() - start, 1)
    summary = write_outputs(states, rows, args.out, run, True)
    print(json.dumps({k: summary[k] for k in ('states', 'all', 'restore_check',
                                              'oracle_repeat')}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
