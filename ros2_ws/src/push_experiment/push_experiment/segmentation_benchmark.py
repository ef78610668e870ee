"""Segmentation benchmark: Euclidean clusters against the edge-aware method.

Scenes on the project's own objects (pybullet_data random_urdfs 0..799 and the
generated shapes, :class:`push_sim.objects.ObjectParams`' defaults; never 800..999),
rendered by :class:`push_sim.sim_cell.SimCell` with the sim PhoXi's noise:

- ``touching``: a settled pile of ``--pile`` objects (``SimCell.load_heap(seed)``);
- ``separated``: objects settled one at a time, then placed in the bin's quadrants
  with at least ``--gap`` between their footprints' bounding boxes.

Both resolutions (640x480, 1032x772) and both methods segment the same frame of
each scene (the same cloud). An object is visible when at least ``--min-pixels``
pixels see it inside the crop volume (above the floor margin, below the wall top, away
from the walls: what any method is given); it is found when a cluster is matched to
it one to one (Hungarian assignment on centroid distance) with its centroid within
``--tolerance`` of the mean of those visible points. Seeded: scene ``i`` of a kind uses seed
``--seed + i``, so the same arguments give the same numbers.

Usage: ``python -m push_experiment.segmentation_benchmark --scenes 20 --out DIR``;
writes ``DIR/summary.json`` (per method, scene kind and resolution: objects, found,
found_fraction, clusters), ``DIR/scenes.json`` (per scene) and ``DIR/config.json``.
"""

import argparse
from dataclasses import replace
import json
import os
import subprocess
import sys

import numpy as np
from push_core.frames import matrix_from_quaternion
from push_perception.filters import interior_mask
from push_perception.pipeline import segment_cloud, SegmentationConfig
from push_sim.heap import HeapObject, HeapState
from push_sim.sim_cell import SimCell, SimConfig
from scipy.optimize import linear_sum_assignment

METHODS = ('euclidean', 'edges')
RESOLUTIONS = ((640, 480), (1032, 772))
KINDS = ('touching', 'separated')


def match_found(centroids: np.ndarray, truth: np.ndarray, tolerance: float) -> int:
    """Objects matched one to one to a cluster with centroid within ``tolerance``.

    Parameters
    ----------
    centroids : (k, 3) float, clusters' centroids, metres
    truth : (m, 3) float, visible objects' centroids, metres
    """
    if len(centroids) == 0 or len(truth) == 0:
        return 0
    d = np.linalg.norm(np.asarray(truth)[:, None] - np.asarray(centroids)[None], axis=2)
    rows, cols = linear_sum_assignment(np.where(d <= tolerance, d, 1e3))
    return int((d[rows, cols] <= tolerance).sum())


def visible_centroids(points_bin: np.ndarray, ids: np.ndarray, min_pixels: int) -> np.ndarray:
    """Mean visible point of every object seen by at least ``min_pixels`` pixels."""
    flat = ids.reshape(-1)
    pts = points_bin.reshape(-1, 3)
    sel = flat >= 0
    counts = np.bincount(flat[sel])
    seen = np.flatnonzero(counts >= min_pixels)
    sums = np.stack([np.bincount(flat[sel], weights=pts[sel, k]) for k in range(3)], axis=1)
    return sums[seen] / counts[seen, None]


def separated_state(cell: SimCell, seed: int, gap: float) -> HeapState:
    """Objects settled alone, placed in the quadrants, footprints ``gap`` apart."""
    length, width = cell.config.bin.size[:2]
    centres = [(sx * length / 4, sy * width / 4) for sx in (-1, 1) for sy in (-1, 1)]
    placed, boxes = [], []
    for k, centre in enumerate(centres):  # four objects, not points
        cell.load_heap(seed * 4 + k, 1)
        state = cell.state()
        if not state.objects:
            continue
        truth = cell.ground_truth(with_touches=False)[0]
        lo, hi = truth.footprint.min(axis=0), truth.footprint.max(axis=0)
        shift = np.asarray(centre) - (lo + hi) / 2
        box = (lo + shift, hi + shift)
        inside = (np.abs(box[0]) < [length / 2, width / 2]).all() and (
            np.abs(box[1]) < [length / 2, width / 2]).all()
        apart = all(np.maximum(b[0] - box[1], box[0] - b[1]).max() >= gap for b in boxes)
        if not (inside and apart):
            continue
        pose = np.array(state.objects[0].pose, dtype=np.float64)
        pose[:2] += shift
        placed.append(HeapObject(len(placed), state.objects[0].spec, pose))
        boxes.append(box)
    return HeapState(seed=seed, friction=state.friction, bin_size=tuple(cell.config.bin.size),
                     objects=placed)


def segment_frame(points: np.ndarray, ids: np.ndarray, sensor_to_bin, args) -> dict:
    """Found objects of one frame per method."""
    config = SegmentationConfig(sensor_to_bin=sensor_to_bin)
    rot = _rotation(sensor_to_bin)
    points_bin = points.astype(np.float64) @ rot.T + np.asarray(sensor_to_bin[:3])
    # What segmentation can see: the points inside the crop volume (a standing object
    # taller than the bin has its top cut by every method alike).
    inside = interior_mask(points_bin.reshape(-1, 3), config.bin_size, config.floor_margin,
                           config.wall_margin).reshape(ids.shape)
    truth = visible_centroids(points_bin, np.where(inside, ids, -1), args.min_pixels)
    out = {'objects': int(len(truth))}
    for method in METHODS:
        objects = segment_cloud(points, replace(config, segmentation_method=method))
        found = match_found(np.array([o.centroid for o in objects]).reshape(-1, 3), truth,
                            args.tolerance)
        out[method] = {'clusters': len(objects), 'found': found}
    return out


def _rotation(pose) -> np.ndarray:
    return matrix_from_quaternion(np.asarray(pose[3:], dtype=np.float64))


def run(args) -> dict:
    """Every scene at every resolution; returns {'scenes': [...], 'summary': {...}}."""
    scenes = []
    for width, height in (tuple(int(v) for v in r.split('x')) for r in args.resolutions):
        base = SimConfig(with_robot=False)
        cfg = replace(base, camera=replace(base.camera, width=width, height=height))
        with SimCell(cfg) as cell:
            for kind in KINDS:
                for i in range(args.scenes):
                    seed = args.seed + i
                    if kind == 'touching':
                        cell.load_heap(seed, args.pile)
                    else:
                        cell.restore(separated_state(cell, seed, args.gap))
                    points, ids = cell.render(seed=[seed, 0])
                    row = segment_frame(points, ids, cell.sensor_to_bin, args)
                    row.update(kind=kind, seed=seed, resolution=f'{width}x{height}')
                    scenes.append(row)
                    print(json.dumps(row), file=sys.stderr)
    return {'scenes': scenes, 'summary': summarise(scenes)}


def summarise(scenes: list) -> dict:
    """summary[method][kind][resolution] = {objects, found, found_fraction, clusters}.

    ``clusters`` counts every cluster the method returned (over-segmentation and
    objects below ``--min-pixels`` show there; ``found`` does not penalise them).
    """
    summary = {}
    for method in METHODS:
        for row in scenes:
            cell = summary.setdefault(method, {}).setdefault(row['kind'], {}).setdefault(
                row['resolution'], {'objects': 0, 'found': 0, 'clusters': 0})
            cell['objects'] += row['objects']
            cell['found'] += row[method]['found']
            cell['clusters'] += row[method]['clusters']
        for kinds in summary[method].values():
            for cell in kinds.values():
                cell['found_fraction'] = round(cell['found'] / max(cell['objects'], 1), 4)
    return summary


def source_state(root: str) -> dict:
    """Commit and dirty flag of the repository at ``root``."""
    def git(*a):
        return subprocess.run(['git', *a], cwd=root, capture_output=True, text=True).stdout
    return {'commit': git('rev-parse', 'HEAD').strip(),
            'dirty': bool(git('status', '--porcelain', '--untracked-files=no').strip())}


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenes', type=int, default=12, help='scenes per kind')
    parser.add_argument('--pile', type=int, default=8)
    parser.add_argument('--seed', type=int, default=2500)
    parser.add_argument('--gap', type=float, default=0.025)
    parser.add_argument('--min-pixels', type=int, default=400)
    parser.add_argument('--tolerance', type=float, default=0.015)
    parser.add_argument('--resolutions', nargs='+',
                        default=[f'{w}x{h}' for w, h in RESOLUTIONS])
    parser.add_argument('--out', default='')
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    result = run(args)
    print(json.dumps(result['summary'], indent=1))
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        root = os.path.dirname(os.path.abspath(__file__))
        config = {'command': ' '.join(['python -m push_experiment.segmentation_benchmark']
                                      + list(sys.argv[1:] if argv is None else argv)),
                  'args': vars(args), 'source': source_state(root)}
        for name, data in (('summary.json', result['summary']),
                           ('scenes.json', result['scenes']), ('config.json', config)):
            with open(os.path.join(args.out, name), 'w') as f:
                json.dump(data, f, indent=1)
                f.write('\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
