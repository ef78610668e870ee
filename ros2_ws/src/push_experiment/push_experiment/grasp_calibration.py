"""Calibration of robust grasp quality against grasps executed in the simulated cell.

A robust quality is a predicted probability of success (issue 12). Here it is compared
with outcomes: on heaps drawn as Algorithm 1 draws them (``push_experiment.dataset.
generate_scenario``, the study's ``StudyConfig``: random_urdfs 000..799 and the
generated shapes, never 800..999), each heap as first dropped ('start') and as saved
after Algorithm 1's grasps ('saved') is evaluated twice:

- ``mesh``: on its ground-truth meshes (``grasp_quality.evaluate``, the study's grasps
  per object and samples), as the study measures quality;
- ``observed``: on the segmented cloud the cell decides on: the sim PhoXi's default
  view, ``SCAN_MULTIPLIER`` noisy frames fused per pixel (median), segmented with
  ``push_perception.pipeline`` and evaluated as ``grasp_quality_node`` does, with the
  node's default parameters.

Every object's (cluster's) best parallel-jaw and best suction grasp is then executed
with ``push_sim.grasp_execution.execute_grasp`` on the heap restored exactly,
with the cell's execution error ``EXECUTION_ERROR`` (seeded per grasp); an observed
grasp names no object (whatever rises with the gripper counts).

Two phases, on disjoint heaps of one master seed:

``fit``
    Heaps drawn and grasps chosen with the pre-calibration noise
    (``PRE_CALIBRATION``, the Dex-Net-style values the project started from, so the fit
    reruns the same at any later commit); each executed grasp is also re-scored
    (``grasp_quality.evaluate.grasp_qualities``, ``RESCORE_SAMPLES`` samples, the same
    standard normals for every setting) under every noise setting of
    ``noise_grid()``: the pose noise of ``grasp_quality.grippers.Uncertainty``
    (``PRE_CALIBRATION``) scaled by one factor, and the friction standard deviation.
    :func:`fit` picks, per source, the setting with the lowest expected calibration
    error over both grippers' grasps.
``heldout``
    With the fitted values made the defaults, new heaps: grasps chosen and predicted by
    the code as it is, executed; per gripper and source the reliability bins, ECE and
    Brier score (``grasp_quality.calibration``) go into ``summary.json``.

::

    python -m push_experiment.grasp_calibration fit --heaps 90 --out DIR
    python -m push_experiment.grasp_calibration heldout --heaps 90 --first 90 --out DIR
    python -m push_experiment.grasp_calibration report --csv DIR/heldout_grasps_*.csv \
        --out DIR
"""

import argparse
import csv
from dataclasses import replace
import json
import math
import multiprocessing
import pathlib
import sys
import time

import numpy as np
from push_core import gripper
from push_experiment.config import CELL_GRASP_ERROR, CELL_SCAN_MULTIPLIER

#: Execution error of the cell (per axis, m; rotation vector, rad; see
#: ``config.CELL_GRASP_ERROR``).
EXECUTION_ERROR = CELL_GRASP_ERROR
#: The quality model's noise before calibration (``grasp_quality.grippers.Uncertainty``
#: fields: grasp translation m, grasp rotation rad, object translation m, object rotation
#: rad, friction sd, centre-of-mass translation m): Dex-Net-style values (issue 3).
PRE_CALIBRATION = (0.005, 0.001, 0.001, 0.01, 0.1, 0.0025)
#: Noisy frames fused per observed capture (the cell's PhoXi ScanMultiplier).
SCAN_MULTIPLIER = CELL_SCAN_MULTIPLIER
#: The points model's noise the fit grid scales (grasp_quality.grippers.Uncertainty
#: fields): the cell's execution error on the gripper, the object's folded into it.
POINTS_BASE_FIELDS = (0.002, 0.02, 0.0, 0.0, 0.1, 0.002)
#: Samples of the re-scoring of an executed grasp.
RESCORE_SAMPLES = 64
#: Scale factors of the pose noise and friction standard deviations of the fit grid.
POSE_SCALES = (0.0, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.5)
FRICTION_SDS = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4)
SOURCES = ('mesh', 'observed')
GRASP_KINDS = ('parallel_jaw', 'suction')

COLUMNS = ('phase', 'source', 'gripper', 'predicted_quality', 'outcome', 'heap_id',
           'heap_seed', 'attempt', 'stage', 'object_id', 'picked_id', 'n_objects',
           'n_clusters', 'phase_reached', 'rise', 'message', 'exec_wall_s', 'failure',
           'approach_tilt')


def noise_grid() -> list[tuple[float, float]]:
    """(pose scale, friction sd) of every fit setting, scale-major."""
    return [(s, f) for s in POSE_SCALES for f in FRICTION_SDS]


def grid_column(scale: float, friction_sd: float) -> str:
    """CSV column of the re-scored quality under one setting."""
    return f'q_s{scale:g}_f{friction_sd:g}'


def scaled_uncertainty(scale: float, friction_sd: float, base=None):
    """``base`` (default ``PRE_CALIBRATION``) with every pose standard deviation times
    ``scale`` and the friction standard deviation ``friction_sd``."""
    from grasp_quality.grippers import Uncertainty
    base = Uncertainty(*PRE_CALIBRATION) if base is None else base
    return replace(base, grasp_translation=scale * base.grasp_translation,
                   grasp_rotation=scale * base.grasp_rotation,
                   object_translation=scale * base.object_translation,
                   object_rotation=scale * base.object_rotation,
                   com_translation=scale * base.com_translation, friction_sd=friction_sd)


def phase_settings(phase: str) -> tuple:
    """(StudyConfig, observed QualityParams) of a phase: ``heldout`` the defaults as they
    are (the study's, and grasp_quality_node's: what the cell decides with), ``fit``
    the same with the mesh noise ``PRE_CALIBRATION``, identity calibration maps and the
    jaws not reranked (the rows log the raw robust quality the maps and trees are fitted
    on)."""
    from grasp_quality.calibration import IDENTITY_MAP
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from push_experiment.config import StudyConfig
    observed = GraspQualityNodeParams().quality_params()
    if phase == 'heldout':
        return StudyConfig(), observed
    if phase == 'fit':
        # Observed grasps are chosen with the points model's defaults
        # (grasp_quality.grippers.POINTS_UNCERTAINTY, the execution error), which the
        # grid then scales. The calibration maps are the identity: the fit logs the raw
        # robust quality, which the maps are fitted on (``calibrate``); the best grasp is
        # chosen on it either way.
        observed = replace(observed, jaw_calibration=IDENTITY_MAP,
                           suction_calibration=IDENTITY_MAP, jaw_rerank=False)
        return StudyConfig(quality_uncertainty=PRE_CALIBRATION), observed
    raise ValueError(f"expected phase 'fit' or 'heldout', got {phase!r}")


def observed_objects(cell, seed, params) -> tuple[list, int]:
    """ObservedObjects of the segmented clusters of the cell's heap as the cell sees it
    (what grasp_quality_node receives), and the number of clusters."""
    from grasp_quality.scene import ObservedObject
    from push_perception.pipeline import segment_cloud, SegmentationConfig
    config = SegmentationConfig(sensor_to_bin=tuple(cell.sensor_to_bin),
                                bin_size=tuple(cell.config.bin.size))
    # One frame of SCAN_MULTIPLIER fused scans (camera.fuse_scans), scan j seeded [*seed, j].
    segments = segment_cloud(cell.render_cloud(seed, SCAN_MULTIPLIER), config)
    objects = [ObservedObject(np.asarray(seg.points, dtype=np.float64), int(seg.id),
                              footprint=seg.footprint)
               for seg in segments
               if len(seg.points) >= MIN_POINTS and np.max(seg.points[:, 2]) > 1e-3]
    return objects, len(segments)


#: Fewest points of a graspable cluster (grasp_quality.scene.MIN_OBJECT_POINTS).
MIN_POINTS = 10


def observed_params(cell, params):
    """``params`` with the height map's camera at the cell's sensor position."""
    return replace(params, heightmap=replace(params.heightmap,
                                             camera=tuple(cell.sensor_to_bin[:3])))


def mesh_bodies(cell) -> list:
    """Bodies of the cell's objects (ground-truth meshes, masses, centres of mass), as
    the study evaluates them (``quality.mesh_objects``)."""
    from grasp_quality.scene import body_from_mesh_object
    from push_experiment.quality import mesh_objects
    return [body_from_mesh_object(o, i)
            for i, o in enumerate(mesh_objects(cell.ground_truth(with_touches=False)))]


def rescored(score, grasp, params, key, base=None) -> dict:
    """Quality of ``grasp`` under every setting of :func:`noise_grid` (common normals);
    ``score(grasp, params, rng)`` -> float, ``base`` the Uncertainty the grid scales."""
    out = {}
    for scale, fsd in noise_grid():
        p = replace(params, num_samples=RESCORE_SAMPLES,
                    uncertainty=scaled_uncertainty(scale, fsd, base))
        out[grid_column(scale, fsd)] = round(float(score(grasp, p,
                                                         np.random.default_rng(key))), 6)
    return out


def mesh_scorer(bodies, obstacles):
    """``score`` of :func:`rescored` for grasps on ground-truth bodies."""
    from grasp_quality.evaluate import grasp_qualities
    index = {b.object_id: i for i, b in enumerate(bodies)}

    def score(g, p, rng):
        i = index[g.object_id]
        return grasp_qualities(bodies[i], obstacles[i], g.kind, g.position[None],
                               g.rotation[None], [g.width], p, rng)[0]
    return score


def points_scorer(objects, size, params):
    """``score`` of :func:`rescored` for grasps planned on the observed points."""
    from grasp_quality import observed
    from grasp_quality.heightmap import HeightMap
    hm = HeightMap([o.points for o in objects], None, size, params.heightmap)
    masses, coms = hm.mass_properties(len(objects), params.density)
    index = {int(o.object_id): k for k, o in enumerate(objects)}

    def score(g, p, rng):
        k = index[g.object_id]
        c = observed.Candidates(g.position[None], g.rotation[None], np.array([g.width]))
        s = p.num_samples
        if g.kind == 'parallel_jaw':
            return observed.jaw_quality(hm, k, c, p.jaw, p.friction, p.uncertainty, s, s,
                                        1, rng)[0][0]
        return observed.suction_quality(hm, k, c, coms[k], max(masses[k], 1e-6),
                                        p.suction, p.friction, p.uncertainty, s, s, 1,
                                        rng)[0][0]
    return score


#: Per-grasp diagnostics of the points model logged by the fit (``f_`` + name;
#: grasp_quality.observed_features).
JAW_FEATURES = ('tip_height', 'contact_wall', 'profile_tilt', 'com_dz', 'closing_width',
                'seen_width_tip', 'seen_width_centre', 'seen_ratio',
                'normal_angle', 'local_top', 'depth_below_top', 'height_fraction',
                'edge_fraction', 'edge_slope', 'unseen_fraction', 'torque_arm',
                'gravity_torque', 'hold_q', 'hold_free')
SUCTION_FEATURES = ('rim_strain', 'rim_residual', 'rim_coverage', 'quadric_flatness', 'roughness',
                    'tilt', 'edge_distance', 'com_arm', 'gravity_torque', 'torque_ratio',
                    'mass')
FEATURE_COLUMNS = tuple(f'f_{k}' for k in dict.fromkeys(JAW_FEATURES + SUCTION_FEATURES))


def points_featurer(objects, size, params):
    """``features(grasp, key)`` -> {f_name: value} of a grasp planned on the observed
    points (grasp_quality.observed_features at the nominal grasp; for jaws also the
    hold model's inputs, ``hold_q`` and ``hold_free``, sampled with seed ``key``)."""
    from grasp_quality import observed, observed_features
    from grasp_quality.heightmap import HeightMap
    hm = HeightMap([o.points for o in objects], None, size, params.heightmap)
    masses, coms = hm.mass_properties(len(objects), params.density)
    index = {int(o.object_id): k for k, o in enumerate(objects)}

    def features(g, key):
        k = index[g.object_id]
        c = observed.Candidates(g.position[None], g.rotation[None], np.array([g.width]))
        if g.kind == 'parallel_jaw':
            f = observed_features.jaw_features(hm, k, c, params.jaw, masses[k], coms[k])
            # The hold model's inputs re-sampled (RESCORE_SAMPLES): the robust quality q
            # and the collision-free fraction c of observed.jaw_quality.
            detail = {}
            observed.jaw_quality(hm, k, c, params.jaw, params.friction, params.uncertainty,
                                 RESCORE_SAMPLES, RESCORE_SAMPLES, 1,
                                 np.random.default_rng(key), hold=None, detail=detail)
            f.update({'hold_q': detail['robust'], 'hold_free': detail['free']})
        else:
            f = observed_features.suction_features(hm, k, objects[k].points, c,
                                                   params.suction, masses[k], coms[k])
        return {f'f_{name}': round(float(v[0]), 6) for name, v in f.items()}
    return features


def source_rows(cell, state, source: str, key, context: dict, grid: bool) -> list[dict]:
    """Evaluate the heap ``state`` from ``source``, execute every best grasp on the heap
    restored exactly; one row per grasp (with the re-scored qualities when ``grid``, the
    points model's diagnostics when ``context['features']``)."""
    from grasp_quality.evaluate import (evaluate_bodies, evaluate_observed_scene,
                                        scene_obstacles)
    from push_sim.grasp_execution import execute_grasp, GraspExecParams
    cell.restore(state)
    size = tuple(cell.config.bin.size)
    base = featurer = None
    if source == 'mesh':
        params = context['mesh_params']
        bodies, clusters = mesh_bodies(cell), len(state.objects)
        params = replace(params, max_best_grasps=2 * len(bodies) + 1)
        result = evaluate_bodies(bodies, size, params, np.random.default_rng(key))
        score = mesh_scorer(bodies, scene_obstacles(bodies, size)) if grid else None
    else:
        from grasp_quality.grippers import Uncertainty
        params = observed_params(cell, context['observed_params'])
        objects, clusters = observed_objects(cell, [*key, 7], params)
        params = replace(params, max_best_grasps=2 * len(objects) + 1)
        result = evaluate_observed_scene(objects, None, size, params,
                                         np.random.default_rng(key))
        score = points_scorer(objects, size, params) if grid else None
        featurer = (points_featurer(objects, size, params) if context.get('features')
                    else None)
        base = Uncertainty(*POINTS_BASE_FIELDS)
    exec_params = GraspExecParams(position_noise=EXECUTION_ERROR[0],
                                  rotation_noise=EXECUTION_ERROR[1])
    rows = []
    for g_no, g in enumerate(result.best_grasps):
        cell.restore(state)
        start = time.perf_counter()
        target = g.object_id if source == 'mesh' else None
        out = execute_grasp(cell, g.kind, g.position, g.rotation, g.width, target,
                            exec_params, settle=False,
                            rng=np.random.default_rng([*key, SOURCES.index(source), g_no]))
        row = dict(context['row'], source=source, gripper=g.kind,
                   predicted_quality=round(float(g.quality), 6), outcome=int(out.success),
                   object_id=g.object_id,
                   picked_id=-1 if out.object_id is None else int(out.object_id),
                   n_objects=len(state.objects), n_clusters=clusters,
                   phase_reached=out.phase, rise=round(out.rise, 5), message=out.message,
                   exec_wall_s=round(time.perf_counter() - start, 4), failure=out.failure,
                   approach_tilt=approach_tilt_deg(g.rotation))
        if featurer is not None:
            row.update(featurer(g, [*key, SOURCES.index(source), g_no, 2]))
        if grid:
            row.update(rescored(score, g, params, [*key, SOURCES.index(source), g_no, 1],
                                base))
        rows.append(row)
    return rows


_WORLD = {}


def _world():
    if not _WORLD:
        from push_experiment.rollout import StudyWorld
        from push_sim.sim_cell import SimCell, SimConfig
        _WORLD['world'] = StudyWorld()
        # Execution (and the observed camera) on a cell of its own: the study's cell
        # stays as Algorithm 1 left it.
        _WORLD['cell'] = SimCell(SimConfig(with_robot=False,
                                           objects=_WORLD['world'].cell.config.objects))
    return _WORLD['world'], _WORLD['cell']


def start_state(scenario, cell, config):
    """The heap of the scenario's attempt as dropped, before Algorithm 1's first grasp
    (line 1 of Algorithm 1 redrawn from the attempt's seed as ``generate_scenario``
    draws it), loaded on ``cell``; returns its state."""
    from push_experiment.dataset import attempt_seed, draw_heap
    rng = np.random.default_rng(attempt_seed(scenario.seed, scenario.attempt))
    n_objects, _, sim_seed = draw_heap(rng, config)
    return cell.load_heap(sim_seed, n_objects)


def heap_stages(scenario, cell, config) -> tuple:
    """The two stages of a heap's grasp trials, (name, state, quality key) each: 'start'
    (the heap as Algorithm 1 drew it, :func:`start_state`) and 'saved' (where it
    stopped)."""
    from push_experiment.dataset import attempt_seed
    return (('start', start_state(scenario, cell, config),
             [attempt_seed(scenario.seed, scenario.attempt), 0]),
            ('saved', scenario.state, list(scenario.quality_key)))


def approach_tilt_deg(rotation) -> float:
    """Degrees between a grasp's approach (its rotation's z column) and straight down,
    to 3 decimals (push_core.gripper.approach_tilt_deg)."""
    return round(gripper.approach_tilt_deg(np.asarray(rotation, dtype=np.float64)[:, 2]), 3)


def with_suction_cone(params, cone: float | None):
    """Observed ``params`` (QualityParams) with the cup's approach cone at ``cone`` deg
    (at most the driver's limit); None: ``params`` as given."""
    if cone is None:
        return params
    return replace(params, suction=replace(params.suction,
                                           max_approach_angle=math.radians(cone)))


def heap_task(index: int, master_seed: int, phase: str, sources=SOURCES, grid: bool = True,
              features: bool = False, suction_cone: float | None = None,
              jaw_rerank: bool | None = None) -> dict:
    """Heap ``index`` of ``master_seed``: Algorithm 1, then the grasp trials of both
    stages and sources (fit: the noise grid when ``grid``, the points model's
    diagnostics when ``features``; the observed cup's cone ``suction_cone`` deg when
    given; ``QualityParams.jaw_rerank`` set to ``jaw_rerank`` unless None).
    Returns ``index``, ``rows``, ``seconds`` and ``reason``."""
    from push_experiment.dataset import generate_scenario
    from push_experiment.quality import quality_params
    from push_experiment.runner import heap_seed
    world, cell = _world()
    config, observed = phase_settings(phase)
    t0 = time.perf_counter()
    scenario, _ = generate_scenario(index, heap_seed(master_seed, index), config, world.cell)
    if scenario is None:
        return {'index': index, 'rows': [], 'seconds': time.perf_counter() - t0,
                'reason': 'every attempt was discarded'}
    if jaw_rerank is not None:
        observed = replace(observed, jaw_rerank=jaw_rerank)
    context = {'mesh_params': quality_params(config),
               'observed_params': with_suction_cone(observed, suction_cone),
               'features': features}
    rows = []
    for stage, state, key in heap_stages(scenario, world.cell, config):
        context['row'] = {'phase': phase, 'heap_id': scenario.heap_id,
                          'heap_seed': scenario.seed, 'attempt': scenario.attempt,
                          'stage': stage}
        for source in sources:
            rows += source_rows(cell, state, source, [int(k) for k in key], context,
                                phase == 'fit' and grid)
    return {'index': index, 'rows': rows, 'seconds': time.perf_counter() - t0, 'reason': ''}


def _task(args):
    return heap_task(*args)


def run(phase: str, n_heaps: int, master_seed: int, first: int, workers: int,
        out_csv: pathlib.Path, stream=sys.stderr, sources=SOURCES, grid: bool = True,
        features: bool = False, suction_cone: float | None = None,
        jaw_rerank: bool | None = None) -> list[dict]:
    """Heaps ``first .. first + n_heaps - 1`` in order on ``workers`` processes; rows
    are appended to ``out_csv`` as heaps finish."""
    with_suction_cone(phase_settings(phase)[1], suction_cone)   # a bad cone fails here
    grid = grid and phase == 'fit'
    columns = (list(COLUMNS) + ([grid_column(*s) for s in noise_grid()] if grid else [])
               + (list(FEATURE_COLUMNS) if features else []))
    tasks = [(i, master_seed, phase, tuple(sources), grid, features, suction_cone,
              jaw_rerank) for i in range(first, first + n_heaps)]
    rows, start = [], time.perf_counter()
    pool = multiprocessing.Pool(workers) if workers > 1 else None
    results = pool.imap(_task, tasks) if pool else map(_task, tasks)
    try:
        with open(out_csv, 'w', newline='') as f:
            writer = csv.DictWriter(f, columns, restval='')
            writer.writeheader()
            for res in results:
                writer.writerows(res['rows'])
                f.flush()
                rows += res['rows']
                ok = sum(r['outcome'] for r in res['rows'])
                print(f"heap {res['index']}: {len(res['rows'])} grasps, {ok} picked, "
                      f"{res['seconds']:.1f} s ({len(rows)} in all, "
                      f"{time.perf_counter() - start:.0f} s) {res['reason']}", file=stream)
    finally:
        if pool:
            pool.terminate()
    return rows


def read_rows(path) -> list[dict]:
    """Rows of a trials CSV with numbers parsed."""
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k in ('predicted_quality', 'rise') or k.startswith('q_s'):
                r[k] = float(v)
            elif k.startswith('f_'):
                r[k] = float(v) if v != '' else float('nan')
            elif k in ('outcome', 'heap_id', 'heap_seed', 'object_id', 'picked_id'):
                r[k] = int(v)
    return rows


def fit(rows: list[dict]) -> dict:
    """Per source: the ECE of every grid setting (per gripper and pooled) and the
    setting with the lowest pooled ECE (both grippers' grasps together)."""
    from grasp_quality.calibration import expected_calibration_error
    out = {}
    for source in SOURCES:
        mine = [r for r in rows if r['source'] == source]
        if not mine:
            continue
        table = []
        for scale, fsd in noise_grid():
            col = grid_column(scale, fsd)
            entry = {'pose_scale': scale, 'friction_sd': fsd}
            for kind in GRASP_KINDS:
                sub = [r for r in mine if r['gripper'] == kind]
                entry[kind] = (expected_calibration_error([r[col] for r in sub],
                                                          [r['outcome'] for r in sub])
                               if sub else None)
            entry['pooled'] = expected_calibration_error([r[col] for r in mine],
                                                         [r['outcome'] for r in mine])
            table.append(entry)
        best = min(table, key=lambda e: (e['pooled'], -e['pose_scale']))
        default = next(e for e in table if e['pose_scale'] == 1.0 and e['friction_sd'] == 0.1)
        out[source] = {'n': len(mine), 'best': best, 'default': default, 'grid': table}
    return out


def feature_aucs(rows: list[dict]) -> dict:
    """Per observed gripper: n, success rate, the predicted quality's AUC and every
    logged diagnostic's (``f_`` columns; grasps where it is NaN left out): the AUC of
    the feature as it is (above 0.5: larger values succeed more often) and its n."""
    from grasp_quality.calibration import roc_auc
    out = {}
    for kind, names in (('parallel_jaw', JAW_FEATURES), ('suction', SUCTION_FEATURES)):
        mine = [r for r in rows if r['source'] == 'observed' and r['gripper'] == kind]
        if not mine:
            continue
        outcome = np.array([r['outcome'] for r in mine], dtype=np.float64)
        entry = {'n': len(mine), 'success_rate': float(outcome.mean()),
                 'predicted_quality': roc_auc([r['predicted_quality'] for r in mine],
                                              outcome)}
        for name in names:
            v = np.array([r.get(f'f_{name}', np.nan) for r in mine], dtype=np.float64)
            ok = np.isfinite(v)
            if ok.sum() < 2:
                continue
            # roc_auc takes values in [0, 1] and uses only their ranks (ties kept).
            dense = np.unique(v[ok], return_inverse=True)[1]
            auc = roc_auc(dense / max(dense.max(), 1), outcome[ok])
            entry[name] = {'auc': None if auc is None else round(auc, 4),
                           'n': int(ok.sum())}
        out[kind] = entry
    return out


def calibration_maps(rows: list[dict], min_block: int = 10) -> dict:
    """Per observed gripper, the isotonic map of predicted quality to success
    (``grasp_quality.calibration.isotonic_map``) fitted on fit-split ``rows``, with the
    rows' calibration summary before and after it (in-sample: the held-out run is the
    test)."""
    from grasp_quality.calibration import calibrated, calibration_summary, isotonic_map
    out = {}
    for kind in GRASP_KINDS:
        mine = [r for r in rows if r['source'] == 'observed' and r['gripper'] == kind]
        if not mine:
            continue
        q = [r['predicted_quality'] for r in mine]
        y = [r['outcome'] for r in mine]
        x_knots, y_knots = isotonic_map(q, y, min_block)
        mapped = calibrated(q, x_knots, y_knots)
        before, after = calibration_summary(q, y), calibration_summary(mapped, y)
        out[kind] = {'knots_x': list(x_knots), 'knots_y': list(y_knots), 'min_block': min_block,
                     'before': {k: before[k] for k in ('n', 'ece', 'auc', 'brier',
                                                       'success_rate', 'mean_predicted')},
                     'after': {k: after[k] for k in ('n', 'ece', 'auc', 'brier',
                                                     'success_rate', 'mean_predicted')}}
    return out


def summarise(rows: list[dict]) -> dict:
    """``calibration_summary`` per gripper: mesh grasps under ``parallel_jaw`` and
    ``suction``, observed ones under ``observed_parallel_jaw``, ``observed_suction``."""
    from grasp_quality.calibration import calibration_summary
    out = {}
    for source in SOURCES:
        for kind in GRASP_KINDS:
            mine = [r for r in rows if r['source'] == source and r['gripper'] == kind]
            if mine:
                name = kind if source == 'mesh' else f'observed_{kind}'
                out[name] = calibration_summary([r['predicted_quality'] for r in mine],
                                                [r['outcome'] for r in mine])
    return out


def reliability_figure(summary: dict, path) -> None:
    """Reliability diagrams of the summary's grippers (success rate against mean
    predicted quality per bin, marker area ~ grasps in the bin; the diagonal is a
    calibrated model)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    names = [n for n in ('parallel_jaw', 'suction', 'observed_parallel_jaw',
                         'observed_suction') if n in summary]
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.4), sharey=True)
    for ax, name in zip(np.atleast_1d(axes), names):
        s = summary[name]
        bins = [b for b in s['bins'] if b['n']]
        ax.plot([0, 1], [0, 1], color='0.6', lw=1)
        ax.scatter([b['mean_predicted'] for b in bins], [b['success_rate'] for b in bins],
                   s=[8 + 400 * b['n'] / s['n'] for b in bins], color='C0')
        ax.plot([b['mean_predicted'] for b in bins], [b['success_rate'] for b in bins],
                color='C0', lw=1)
        ax.set_title(f"{name}\nn {s['n']}, ECE {s['ece']:.3f}, Brier {s['brier']:.3f}",
                     fontsize=8)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel('predicted quality', fontsize=8)
    np.atleast_1d(axes)[0].set_ylabel('success rate (executed)', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def report(csv_paths: list, out: pathlib.Path) -> dict:
    """``summary.json`` and ``reliability.png`` in ``out`` from held-out trial CSVs
    (several runs over disjoint heaps are pooled); returns the summary."""
    rows = [r for path in csv_paths for r in read_rows(path)]
    if any(r['phase'] != 'heldout' for r in rows):
        raise ValueError('expected held-out rows only (phase heldout)')
    keys = [(r['heap_id'], r['stage'], r['source'], r['gripper'], r['object_id']) for r in rows]
    if len(set(keys)) != len(keys):
        raise ValueError('expected disjoint runs, got a heap in two of them')
    heaps = sorted({r['heap_id'] for r in rows})
    summary = {'phase': 'heldout', 'grasps': len(rows), 'heaps': len(heaps),
               'heap_ids': [heaps[0], heaps[-1]] if heaps else [],
               'execution_error': list(EXECUTION_ERROR), 'scan_multiplier': SCAN_MULTIPLIER,
               'csv': [pathlib.Path(p).name for p in csv_paths]}
    summary.update(summarise(rows))
    out.mkdir(parents=True, exist_ok=True)
    (out / 'summary.json').write_text(json.dumps(summary, indent=1) + '\n')
    reliability_figure(summary, out / 'reliability.png')
    return summary


def add_jaw_rerank_arguments(parser, default: str) -> None:
    """``--jaw-rerank`` / ``--no-jaw-rerank`` into ``jaw_rerank`` (True / False; None when
    neither is given, ``default`` saying what happens then)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--jaw-rerank', dest='jaw_rerank', action='store_true', default=None,
                       help=f'the observed jaws reranked by the trees (grasp_quality.'
                       f'jaw_rerank): {default}')
    group.add_argument('--no-jaw-rerank', dest='jaw_rerank', action='store_false',
                       help='the observed jaws chosen on the robust quality')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('phase', choices=('fit', 'heldout', 'report', 'features',
                                          'calibrate'))
    parser.add_argument('--heaps', type=int, default=90)
    parser.add_argument('--first', type=int, default=0, help='index of the first heap')
    parser.add_argument('--seed', type=int, default=2026, help='master seed of the heaps')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--csv', nargs='+', default=[],
                        help='report: held-out trial CSVs; features, calibrate: fit CSVs')
    parser.add_argument('--sources', nargs='+', default=list(SOURCES), choices=SOURCES,
                        help='which inputs choose the grasps (default both)')
    parser.add_argument('--tag', default='', help='suffix of the output file names')
    parser.add_argument('--no-grid', action='store_true',
                        help='fit: do not re-score every grasp under the noise grid')
    parser.add_argument('--features', action='store_true',
                        help="log the points model's per-grasp diagnostics (f_ columns)")
    parser.add_argument('--suction-cone', type=float, default=None,
                        help="fit, heldout: the observed cup's approach cone, deg from "
                        "vertical (default the model's; at most the driver's limit)")
    add_jaw_rerank_arguments(parser, "heldout's default; fit's only with this flag")
    parser.add_argument('--out', required=True, help='results folder')
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.phase in ('features', 'calibrate'):
        rows = [r for path in args.csv for r in read_rows(path)]
        if any(r['phase'] != 'fit' for r in rows):
            raise ValueError('expected fit rows only (phase fit)')
        heaps = sorted({r['heap_id'] for r in rows})
        result = {'csv': [pathlib.Path(p).name for p in args.csv], 'grasps': len(rows),
                  'heaps': len(heaps), 'heap_ids': [heaps[0], heaps[-1]] if heaps else []}
        result.update(feature_aucs(rows) if args.phase == 'features'
                      else calibration_maps(rows))
        name = 'features' if args.phase == 'features' else 'calibration'
        (out / f'{name}{args.tag}.json').write_text(json.dumps(result, indent=1) + '\n')
        print(json.dumps(result, indent=1)[:3000])
        return 0
    if args.phase == 'report':
        summary = report(args.csv or [out / 'heldout_grasps.csv'], out)
        print(json.dumps({k: (v['ece'] if isinstance(v, dict) else v)
                          for k, v in summary.items()}, indent=1))
        return 0
    start = time.perf_counter()
    name = (f'{args.phase}_grasps{args.tag}.csv' if args.phase == 'fit'
            else f'heldout_grasps_{args.first}_{args.first + args.heaps - 1}{args.tag}.csv')
    rows = run(args.phase, args.heaps, args.seed, args.first, args.workers, out / name,
               sources=args.sources, grid=not args.no_grid, features=args.features,
               suction_cone=args.suction_cone, jaw_rerank=args.jaw_rerank)
    result = {'phase': args.phase, 'heaps': [args.first, args.first + args.heaps - 1],
              'master_seed': args.seed, 'grasps': len(rows),
              'seconds': round(time.perf_counter() - start, 1),
              'execution_error': list(EXECUTION_ERROR), 'scan_multiplier': SCAN_MULTIPLIER}
    if args.phase == 'fit':
        if not args.no_grid:
            result['fit'] = fit(rows)
        else:
            result.update(summarise(rows))
        (out / f'fit{args.tag}.json').write_text(json.dumps(result, indent=1) + '\n')
    else:
        result.update(summarise(rows))
        (out / f'heldout_{args.first}_{args.first + args.heaps - 1}{args.tag}.json').write_text(
            json.dumps(result, indent=1) + '\n')
    print(json.dumps({k: v for k, v in result.items() if k != 'fit'}, indent=1)[:2000])
    return 0


if __name__ == '__main__':
    sys.exit(main())
