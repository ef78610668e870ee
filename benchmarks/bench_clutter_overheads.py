"""Benchmark: the two overheads a profile of clutter-removal rounds found, old path vs new.

cProfile of one ``pile_5`` round per mode (issue 26, one worker) found, besides physics,
rendering, IK and grasp evaluation:

1. scan fusion: every frame fuses ``scan_multiplier`` (3) noisy scans per pixel
   (``push_sim.camera.fuse_scans``); ``np.nanmedian`` over the short scan axis runs
   through ``np.ma.median``, a quarter of a grasp_only round's wall time. Now a
   min/max sorting network and the same halving of the middle values.
2. ``sim_lookahead`` on segmented scenes: every predicted push rebuilt the convex hull
   of every object's footprint prism (``forward_model.moved_meshes``), 5 % of a
   ``value:sim_lookahead`` round. Now the hulls are made once per scene
   (``prism_hulls``) and copied with their cache.

Both old paths run in this process on the same inputs, and the outputs are compared bit
for bit: the fused clouds (NaN at the same pixels), the moved prisms (vertices, faces,
face normals) and the predicted Q_o* of every candidate. Inputs: a settled 10-object heap
of the sim cell, its 640 x 480 and 1032 x 772 frames (3 scans), and its segmented scene
(``segment_cloud`` with segmentation_node's defaults) as /plan_push takes it, with
sim_lookahead's candidate pushes and frictions.

Then one whole clutter-removal round (``pile_5``, round 2 of seed 26, one process) per
mode, with the new code and with both old paths patched back in: the same rows
(``rounds.csv``, ``grasps.csv``, ``pushes.csv`` but the measured seconds) and the wall
times (``--modes``; ``--modes`` with no name skips it).

Usage: ``python benchmarks/bench_clutter_overheads.py [--repeats 7] [--seed 3]
[--modes M ...]``. The last line printed is one JSON object (``*_ms`` medians,
``speedup_*``, ``round_seconds`` per mode, ``identical``).
"""

import argparse
from dataclasses import replace
import json
import time
import warnings

import numpy as np
from push_experiment import clutter_removal as cr
from push_experiment.config import StudyConfig
from push_experiment.runner import _process_world
from push_lookahead import forward_model as fm
from push_lookahead import policies as look
from push_perception.pipeline import segment_cloud, SegmentationConfig
from push_planner.policies import PlanContext
from push_planner.scene import BinGeometry, PlannerConfig, Scene, SceneObject
from push_sim import camera
from push_sim.sim_cell import SimCell, SimConfig
from timing import median_ms

SCANS = 3


def nanmedian_fusion(scans) -> np.ndarray:
    """The former ``fuse_scans`` (np.nanmedian over the scans), the baseline."""
    frames = np.asarray(scans)
    k = frames.shape[0]
    valid = np.isfinite(frames[..., 2]) & np.any(frames != 0, axis=-1)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        out = np.nanmedian(np.where(valid[..., None], frames, np.nan), axis=0)
    out[valid.sum(axis=0) < (k + 1) // 2] = np.nan
    return out.astype(np.float32)


def frame_scans(cell, width: int, height: int, seed: int) -> np.ndarray:
    """(3, h, w, 3) float32: the noised scans of one frame, before fusion."""
    params = replace(cell.config.camera, width=width, height=height,
                     scan_multiplier=SCANS)
    z, _, _ = camera.render_rgbd(cell.client, params)
    return np.stack([camera.points_from_depth(camera.add_noise(z, params, g), params)
                     for g in camera.scan_generators([seed, 1], SCANS)])


def same_cloud(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bits where finite, NaN at the same pixels."""
    return bool(np.array_equal(np.isnan(a), np.isnan(b))
                and np.array_equal(a[~np.isnan(a)].view(np.uint32),
                                   b[~np.isnan(b)].view(np.uint32)))


def same_meshes(a: list, b: list) -> bool:
    return all(np.array_equal(x.vertices, y.vertices) and np.array_equal(x.faces, y.faces)
               and np.array_equal(x.face_normals, y.face_normals) for x, y in zip(a, b))


def planner_scene(cell) -> Scene:
    """The heap's segmented scene as /plan_push takes it (footprints, no points)."""
    config = SegmentationConfig(bin_size=tuple(cell.config.bin.size),
                                sensor_to_bin=tuple(cell.sensor_to_bin))
    points, _ = camera.render_cloud(cell.client, replace(cell.config.camera,
                                                         scan_multiplier=SCANS),
                                    camera.scan_generators([0, 1], SCANS))
    objects = segment_cloud(points, config)
    return Scene(tuple(SceneObject(id=int(o.id), centroid=np.asarray(o.centroid),
                                   footprint=np.asarray(o.footprint, dtype=np.float64),
                                   height=float(o.height)) for o in objects),
                 BinGeometry(tuple(cell.config.bin.size)))


def bench_fusion(cell, repeats: int, figures: dict) -> bool:
    identical = True
    for width, height in ((640, 480), (1032, 772)):
        scans = frame_scans(cell, width, height, 0)
        identical &= same_cloud(camera.fuse_scans(scans), nanmedian_fusion(scans))
        new = median_ms(lambda: camera.fuse_scans(scans), repeats)
        old = median_ms(lambda: nanmedian_fusion(scans), repeats)
        key = f'{width}x{height}'
        figures.update({f'fuse_ms_{key}': round(new, 1), f'nanmedian_ms_{key}': round(old, 1),
                        f'speedup_fuse_{key}': round(old / new, 2)})
        print(f'fuse {key}: fuse_scans {new:.1f} ms, np.nanmedian {old:.1f} ms '
              f'({old / new:.1f}x)')
    return identical


def bench_lookahead(cell, repeats: int, figures: dict) -> bool:
    scene, planner = planner_scene(cell), PlannerConfig()
    plans = look.lookahead_candidates(PlanContext(scene, planner), np.random.default_rng(0),
                                      look.SIM_LOOKAHEAD_POLICIES, look.SIM_LOOKAHEAD_TOP)
    jobs = [(p.start, p.end, mu) for p in plans for mu in look.SIM_LOOKAHEAD_FRICTIONS]
    model = look.shared_forward_model()
    model.load(scene, planner.pusher)
    transforms = [model.predict(s, e, mu) for s, e, mu in jobs]
    hulls = fm.prism_hulls(scene)
    identical = all(same_meshes(fm.moved_meshes(scene, t), fm.moved_meshes(scene, t, hulls))
                    for t in transforms)
    old_q = [look.simulated_quality(scene, t) for t in transforms]
    identical &= old_q == [look.simulated_quality(scene, t, hulls=hulls) for t in transforms]
    identical &= look.predicted_qualities(scene, planner.pusher, jobs) == [
        look.simulated_quality(scene, model.predict(s, e, mu)) for s, e, mu in jobs]
    old = median_ms(lambda: [fm.moved_meshes(scene, t) for t in transforms], repeats)
    new = median_ms(lambda: [fm.moved_meshes(scene, t, fm.prism_hulls(scene))
                             if i == 0 else fm.moved_meshes(scene, t, hulls)
                             for i, t in enumerate(transforms)], repeats)
    whole_old = median_ms(lambda: [look.simulated_quality(scene, t) for t in transforms],
                          max(1, repeats // 3))
    whole_new = median_ms(lambda: [look.simulated_quality(scene, t, hulls=h) for h in
                                   [fm.prism_hulls(scene)] for t in transforms],
                          max(1, repeats // 3))
    figures.update({'objects': len(scene.objects), 'predictions': len(jobs),
                    'moved_meshes_ms': round(new, 1), 'moved_meshes_old_ms': round(old, 1),
                    'speedup_moved_meshes': round(old / new, 2),
                    'quality_of_predictions_ms': round(whole_new, 1),
                    'quality_of_predictions_old_ms': round(whole_old, 1),
                    'speedup_quality_of_predictions': round(whole_old / whole_new, 2)})
    print(f'lookahead, {len(scene.objects)} segmented objects, {len(jobs)} predictions: '
          f'moving the prisms {new:.1f} ms, old {old:.1f} ms ({old / new:.1f}x); with their '
          f'grasp evaluation {whole_new:.0f} ms, old {whole_old:.0f} ms '
          f'({whole_old / whole_new:.2f}x)')
    return identical


ROUND_MODES = ('grasp_only', 'threshold:boundary_shear', 'threshold:max_clearance',
               'value:sim_lookahead')


def without_seconds(rows: list) -> list:
    return [{k: v for k, v in r.items() if 'seconds' not in k} for r in rows]


def run_round(cell, scene, mode: str, old: bool) -> tuple:
    """(wall seconds, rows) of one round of ``mode``, on the old paths if ``old``."""
    saved = camera.fuse_scans, look.prism_hulls
    if old:
        camera.fuse_scans = nanmedian_fusion
        look.prism_hulls = lambda s: None       # moved_meshes makes every hull afresh
    try:
        start = time.perf_counter()
        record, grasps, pushes = cr.run_round(cell, scene, mode, {'max_consecutive_failures':
                                                                  cr.MAX_FAILURES})
        return time.perf_counter() - start, without_seconds([record] + grasps + pushes)
    finally:
        camera.fuse_scans, look.prism_hulls = saved


def bench_rounds(modes: list, figures: dict) -> bool:
    cell = _process_world(StudyConfig()).cell
    task = cr.round_tasks(['pile_5'], 3, 0, 26, 5)[2]
    scene = cr.start_scene(cell, task, None)
    identical, seconds = True, {}
    run_round(cell, scene, 'grasp_only', False)      # imports and caches, untimed
    for mode in modes:
        new_s, new_rows = run_round(cell, scene, mode, False)
        old_s, old_rows = run_round(cell, scene, mode, True)
        identical &= new_rows == old_rows
        seconds[mode] = {'new': round(new_s, 2), 'old': round(old_s, 2),
                         'speedup': round(old_s / new_s, 2)}
        print(f'round pile_5/2 {mode}: {new_s:.2f} s, old paths {old_s:.2f} s '
              f'({old_s / new_s:.2f}x), {new_rows[0]["actions"]} actions, same rows: '
              f'{new_rows == old_rows}')
    figures['round_seconds'] = seconds
    return identical


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--seed', type=int, default=3, help='heap seed')
    parser.add_argument('--modes', nargs='*', default=list(ROUND_MODES),
                        help='modes of the whole-round comparison (none: skip it)')
    args = parser.parse_args()
    figures = {}
    with SimCell(SimConfig()) as cell:
        cell.load_heap(args.seed, 10)
        identical = bench_fusion(cell, args.repeats, figures)
        identical &= bench_lookahead(cell, args.repeats, figures)
    if args.modes:
        identical &= bench_rounds(args.modes, figures)
    figures.update(identical=bool(identical), scans=SCANS, repeats=args.repeats)
    print('same bits as the old paths:', identical)
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
