"""record_sim_scenes: simulated clouds of seeded heaps to rosbag2 MCAP + ground truth JSON.

Writes ``<out>/`` (rosbag2 MCAP, ``sensor_msgs/msg/PointCloud2`` on ``/camera/points``),
``<out>.json`` beside it in exactly the format of docs/CONVENTIONS.md (``source``
'pybullet', ``seed`` the first heap's seed), and ``<out>_heaps.json`` with the
HeapState of every recorded heap (restorable with ``SimCell.restore``). Frame 0 of
each heap is the settled heap; each further frame follows one push through the heap
(from the free side of the bin towards the object nearest the bin centre), so a
recording shows objects before and after a push.

Usage::

    record_sim_scenes --out tests/data/sim_heap_seed1 --seeds 1 --frames 2 \\
        --width 320 --height 240
"""

import argparse
from dataclasses import replace
import json
import os
import sys

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_sim.camera import CameraParams
from push_sim.sim_cell import SimCell, SimConfig

BASE_STAMP_NS = 1_700_000_000_000_000_000


def frame_truth(cell: SimCell, points, ids, stamp_ns: int) -> dict:
    """One 'frames' entry: visible centroid, height and touches of every visible object."""
    bin_T = matrix_from_pose(cell.sensor_to_bin)
    objects = []
    for obj in cell.ground_truth():
        visible = points[ids == obj.id]
        if len(visible) == 0:
            continue
        centroid = transform_points(bin_T, visible.astype(np.float64)).mean(axis=0)
        objects.append({'id': int(obj.id), 'centroid': [float(v) for v in centroid],
                        'height': float(obj.height), 'touches': [int(t) for t in obj.touches]})
    return {'stamp_ns': int(stamp_ns), 'objects': objects}


def probe_push(cell: SimCell) -> tuple:
    """A push towards the object nearest the bin centre, from 12 cm on the -x side."""
    truth = cell.ground_truth(with_touches=False)
    target = min(truth, key=lambda o: float(np.linalg.norm(o.com[:2])))
    end = np.array([target.com[0], target.com[1], 0.015])
    start = end - np.array([0.12, 0.0, 0.0])
    start[0] = max(start[0], -0.18)
    return start, end


def record(out: str, seeds: list, n_objects: int, frames: int, camera: CameraParams,
           noise: bool = True) -> dict:
    """Record and return the ground-truth document (also written to ``out + '.json'``).

    The settled HeapStates go to ``out + '_heaps.json'`` (a list of HeapState dicts).
    """
    from push_perception.bag import CloudBagWriter
    from push_perception.cloud import pack_xyz

    doc = {'bin_size': None, 'sensor_to_bin': list(camera.sensor_to_bin),
           'frame_id': camera.frame_id, 'frames': [], 'source': 'pybullet',
           'seed': int(seeds[0])}
    heaps = []
    stamp = BASE_STAMP_NS
    with SimCell(SimConfig(camera=camera, noise=noise)) as cell, \
            CloudBagWriter(out, '/camera/points') as writer:
        doc['bin_size'] = [float(v) for v in cell.config.bin.size]
        for seed in seeds:
            heaps.append(cell.load_heap(seed, n_objects).to_dict())
            for k in range(frames):
                if k > 0:
                    cell.execute_push(*probe_push(cell))
                points, ids = cell.render()
                writer.write_cloud(pack_xyz(points), camera.frame_id, stamp)
                doc['frames'].append(frame_truth(cell, points, ids, stamp))
                stamp += 100_000_000
    with open(out.rstrip('/') + '.json', 'w') as f:
        json.dump(doc, f, indent=1)
    with open(out.rstrip('/') + '_heaps.json', 'w') as f:
        json.dump(heaps, f, indent=1)
    return doc


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', required=True, help='bag folder to create (must not exist)')
    parser.add_argument('--seeds', type=int, nargs='+', default=[1])
    parser.add_argument('--objects', type=int, default=8)
    parser.add_argument('--frames', type=int, default=1, help='frames per heap (pushes + 1)')
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    parser.add_argument('--no-noise', action='store_true')
    args = parser.parse_args(argv)
    if os.path.exists(args.out):
        parser.error(f'{args.out} exists; choose a new folder')
    camera = replace(CameraParams(), width=args.width, height=args.height)
    doc = record(args.out, args.seeds, args.objects, max(1, args.frames), camera,
                 not args.no_noise)
    sys.stdout.write(f'wrote {len(doc["frames"])} frames to {args.out} and '
                     f'{args.out.rstrip("/")}.json\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
