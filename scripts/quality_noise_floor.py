"""Frame-to-frame noise floor of observed grasp quality (issue 12), and what lowers it.

For each of ``--heaps`` unchanged sim heaps (8 objects, seeds 0..), renders ``--frames``
noisy clouds of the simulated PhoXi, segments each (push_perception.pipeline, the node's
defaults) and evaluates Q_o* of the observed clusters (grasp_quality.evaluate_observed_scene
with grasp_quality_node's default parameters and a fixed evaluation seed, as the node
does). The spread of Q_o* over the frames of one heap is the noise floor: the part of a
before/after difference that is only camera noise. Variants (``--fuse K``: one frame
fusing K scans, the sim camera's ``scan_multiplier``, i.e. their per-pixel median, is
segmented; ``--samples``/``--grasps``: the quality model's sample counts) show what
brings it down.

    python scripts/quality_noise_floor.py --heaps 50 --frames 10 [--fuse 1] [--out FILE]

Prints per-setting mean and median standard deviation and writes a JSON summary.
"""

import argparse
import json
import pathlib
import time

import numpy as np


def observed(points, config):
    """ObservedObjects of one sensor-frame cloud (the segmentation node's pipeline)."""
    from grasp_quality.scene import ObservedObject
    from push_perception.pipeline import segment_cloud
    objects = []
    for seg in segment_cloud(points, config):
        if len(seg.points) < 10 or len(seg.footprint) < 3:
            continue
        objects.append(ObservedObject(np.asarray(seg.points, dtype=np.float64), seg.id,
                                      footprint=seg.footprint, height=seg.height))
    return objects


def fused(cell, k: int, seed: int):
    """One frame of ``k`` fused scans (the sim camera's ``scan_multiplier``, scan j seeded
    ``[seed, j]``): push_sim.camera.fuse_scans, the per-pixel median, NaN where
    fewer than half of the scans are valid."""
    return cell.render(seed=seed, scan_multiplier=k)[0]


def measure(heaps: int, frames: int, fuse: int, samples: int, grasps: int) -> dict:
    from dataclasses import replace
    from grasp_quality.evaluate import evaluate_observed_scene
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from push_perception.pipeline import SegmentationConfig
    from push_sim.sim_cell import SimCell, SimConfig
    # grasp_quality_node's defaults (its calibrated observed-cloud noise), as the cell
    # evaluates; until issue 12's calibration these were QualityParams()'s.
    params = replace(GraspQualityNodeParams().quality_params(), num_samples=samples,
                     grasps_per_object=grasps)
    per_heap = []
    with SimCell(SimConfig(with_robot=False)) as cell:
        config = SegmentationConfig(sensor_to_bin=tuple(cell.sensor_to_bin),
                                    bin_size=tuple(cell.config.bin.size))
        for h in range(heaps):
            cell.load_heap(h, 8)
            qs, clusters = [], []
            for f in range(frames):
                points = (fused(cell, fuse, 1000 * (f + 1) + h) if fuse > 1
                          else cell.render(seed=[h, 10_000 + f])[0])
                objects = observed(points, config)
                clusters.append(len(objects))
                if not objects:
                    qs.append(0.0)
                    continue
                result = evaluate_observed_scene(objects, None, cell.config.bin.size, params,
                                                 np.random.default_rng(0))
                qs.append(float(result.q_overall))
            per_heap.append({'heap_seed': h, 'q_overall': qs, 'std': float(np.std(qs)),
                             'clusters': clusters})
    stds = np.array([r['std'] for r in per_heap])
    return {'heaps': heaps, 'frames': frames, 'fuse': fuse, 'num_samples': samples,
            'grasps_per_object': grasps, 'mean_std': float(stds.mean()),
            'median_std': float(np.median(stds)), 'max_std': float(stds.max()),
            'per_heap': per_heap}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=50)
    parser.add_argument('--frames', type=int, default=10)
    parser.add_argument('--fuse', type=int, default=1, help='median of K frames per sample')
    parser.add_argument('--samples', type=int, default=32, help='perturbation samples')
    parser.add_argument('--grasps', type=int, default=100, help='grasps per object')
    parser.add_argument('--out', default='', help='JSON summary file')
    args = parser.parse_args(argv)
    start = time.perf_counter()
    result = measure(args.heaps, args.frames, args.fuse, args.samples, args.grasps)
    result['seconds'] = round(time.perf_counter() - start, 1)
    print(f'fuse {args.fuse}, samples {args.samples}, grasps {args.grasps}: Q_o* std over '
          f'{args.frames} frames, {args.heaps} heaps: mean {result["mean_std"]:.4f}, median '
          f'{result["median_std"]:.4f}, max {result["max_std"]:.4f} [{result["seconds"]} s]')
    if args.out:
        path = pathlib.Path(args.out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
