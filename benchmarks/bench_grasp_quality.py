"""Benchmark of grasp_quality: a heap of 10 objects, 100 grasps per object, both grippers.

Each heap (boxes, cylinders, convex blobs; grasp_quality.synthetic.random_heap) is
evaluated from its ground-truth meshes and from its top-down observation (2 mm grid),
with the default QualityParams (100 grasps per object and gripper); the observation
twice: by the points model (``observed``, what /evaluate_grasps runs) and by the
footprint-prism model it replaced (``observed_prism``, the baseline, same process).
Prints per-stage median times and, as its last line, one JSON object;
``median_ms_10_objects`` is the larger of the mesh and points models' median wall
time for the whole heap (target < 150 ms on the project's 2-core machine); CPU times
and the load average are printed too, since other processes on a shared machine
inflate wall time.

    python benchmarks/bench_grasp_quality.py [--heaps 3] [--repeats 5] [--no-jaw-rerank]
"""

import argparse
import json
import os
import statistics
import time

from grasp_quality import evaluate as ev
from grasp_quality import synthetic
import numpy as np

STAGES = ('bodies', 'jaw_sampling', 'jaw_collision', 'jaw_quality', 'jaw_rerank',
          'suction_sampling',
          'suction_collision', 'suction_quality')
#: The baseline: the footprint-prism model of issue 3 on the same observation.
PRISM = ev.QualityParams(observed_model='prism')


def _run(kind, heap, observed, params, seed):
    rng = np.random.default_rng(seed)
    start, cpu = time.perf_counter(), time.process_time()
    if kind == 'mesh':
        result = ev.evaluate_mesh_scene(heap, params=params, rng=rng)
    elif kind == 'observed_prism':
        result = ev.evaluate_observed_scene(observed, None, params=PRISM, rng=rng)
    else:
        result = ev.evaluate_observed_scene(observed, None, params=params, rng=rng)
    return (1e3 * (time.perf_counter() - start), 1e3 * (time.process_time() - cpu),
            result)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=3)
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--no-jaw-rerank', action='store_true',
                        help="the points model's jaws chosen on the robust quality (the "
                             'default reranks them with the trees)')
    args = parser.parse_args()
    params = ev.QualityParams(jaw_rerank=not args.no_jaw_rerank)
    totals = {'mesh': [], 'observed': [], 'observed_prism': []}
    cpu = {k: [] for k in totals}
    stages = {k: {s: [] for s in STAGES} for k in totals}
    qualities = {k: [] for k in totals}
    for h in range(args.heaps):
        heap = synthetic.random_heap(np.random.default_rng(100 + h), 10)
        if len(heap) != 10:
            raise RuntimeError(f'expected a heap of 10 objects, got {len(heap)}')
        observed, _ = synthetic.observe_mesh_scene(heap)
        for kind in totals:
            _run(kind, heap, observed, params, 0)  # warm-up (imports, caches)
            for r in range(args.repeats):
                ms, cpu_ms, result = _run(kind, heap, observed, params, r)
                totals[kind].append(ms)
                cpu[kind].append(cpu_ms)
                for s in STAGES:
                    stages[kind][s].append(1e3 * result.timings.get(s, 0.0))
            qualities[kind].append((result.q_jaw, result.q_suction))
    for kind in totals:
        print(f'{kind:>14}: median {statistics.median(totals[kind]):7.1f} ms per heap '
              f'(min {min(totals[kind]):.1f}, max {max(totals[kind]):.1f}) over '
              f'{len(totals[kind])} runs; CPU time median '
              f'{statistics.median(cpu[kind]):.1f} ms')
        for s in STAGES:
            print(f'          {s:<18} {statistics.median(stages[kind][s]):7.1f} ms')
        print('          Q_j*, Q_s* per heap: '
              + ', '.join(f'({j:.2f}, {q:.2f})' for j, q in qualities[kind]))
    medians = {k: statistics.median(v) for k, v in totals.items()}
    print(json.dumps({
        'benchmark': 'grasp_quality', 'objects': 10, 'grasps_per_object': 100,
        'grippers': ['parallel_jaw', 'suction'], 'heaps': args.heaps,
        'repeats': args.repeats, 'median_ms_mesh': round(medians['mesh'], 1),
        'median_ms_observed': round(medians['observed'], 1),
        'median_ms_observed_prism_baseline': round(medians['observed_prism'], 1),
        'median_ms_10_objects': round(max(medians['mesh'], medians['observed']), 1),
        'median_cpu_ms_mesh': round(statistics.median(cpu['mesh']), 1),
        'median_cpu_ms_observed': round(statistics.median(cpu['observed']), 1),
        'median_cpu_ms_observed_prism_baseline': round(
            statistics.median(cpu['observed_prism']), 1),
        'load_average_1min': round(os.getloadavg()[0], 2),
        'stage_median_ms': {k: {s: round(statistics.median(v), 2) for s, v in d.items()}
                            for k, d in stages.items()},
        'target_ms': 150.0}))


if __name__ == '__main__':
    main()
