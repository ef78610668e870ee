"""Benchmark: clearance tables and finger_clearance's scores, every policy's plan time.

``/plan_push`` runs a policy on whatever scene a client or the segmentation sends,
within the planner's limits (``max_objects``, ``max_footprint_vertices``).
``finger_clearance`` scores every object x direction by the capped gaps of the scene
after that push. Measured here, in this process, on seeded scenes:

1. ``clearance_scores`` (pairwise distances once, row i per moved object) against
   ``clearance_scores_reference`` (every gap of every moved scene recomputed, the
   direct way) on the same inputs: wall time (best of ``--repeats``), ratio, and the
   largest difference of the two (0: the same scores);
2. ``clearance_table`` (SAT on the pairs that can be a first contact, projections
   from support vertices) against ``clearance_table(..., every_pair=True)`` (every
   pair, every vertex: the direct way) on the unbounded table of 16 directions and
   their opposites (max_clearance_paper's): wall time, ratio, whether equal to the bit;
3. ``plan_push`` per policy (ours, the paper-literal five, finger_clearance), one call
   each (the planner's own time, FCL included; sim_lookahead has its own benchmark).

Scenes: random boxes (4 vertices, ``push_planner.synthetic.random_box_scene``) of 10
and 30 objects, and a grid of 50 discs of 200 vertices (segmentation hulls have 10 to
200), the reviewer's worst case within the default limits.

Usage: ``python benchmarks/bench_clearance.py [--repeats 3] [--skip-reference-above 30]
[--vertices 200] [--no-reference]`` (``--vertices 1000``: the scene check's limit).
The last line printed is one JSON object.
"""

import argparse
import json
import os
import time

import numpy as np

BASE = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
        'cluster_diffusion')
POLICIES = BASE + tuple(f'{p}_paper' for p in BASE) + ('finger_clearance',)


def disc_grid_scene(count=50, vertices=200, radius=0.012):
    """``count`` discs of ``vertices`` vertices on a grid filling the default bin."""
    from push_planner.scene import BinGeometry, Scene, SceneObject
    bin_geometry = BinGeometry()
    half = bin_geometry.half_extents
    cols = int(np.ceil(np.sqrt(count * half[0] / half[1])))
    rows = int(np.ceil(count / cols))
    xs = np.linspace(-half[0] + 0.02, half[0] - 0.02, cols)
    ys = np.linspace(-half[1] + 0.02, half[1] - 0.02, rows)
    angles = np.linspace(0.0, 2 * np.pi, vertices, endpoint=False)
    ring = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    objects = []
    for k in range(count):
        centre = np.array([xs[k % cols], ys[k // cols]])
        objects.append(SceneObject(k, np.array([centre[0], centre[1], 0.015]),
                                   ring + centre, 0.03))
    return Scene(tuple(objects), bin_geometry)


def scenes(seed, vertices=200):
    from push_planner.synthetic import random_box_scene
    rng = np.random.default_rng(seed)
    return {'boxes_10': random_box_scene(10, rng, max_tries=50000),
            'boxes_30': random_box_scene(30, rng, max_tries=50000),
            f'discs_50x{vertices}': disc_grid_scene(vertices=vertices)}


def best_of(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--skip-reference-above', type=int, default=30,
                        help='objects above which the reference runs once (it is slow)')
    parser.add_argument('--vertices', type=int, default=200,
                        help="the discs' vertices (the scene check allows up to 1000)")
    parser.add_argument('--no-reference', action='store_true',
                        help='time the policies only (the reference takes minutes on '
                             'large discs)')
    args = parser.parse_args()
    from push_planner.candidates import unit_directions
    from push_planner.clearance import (clearance_scores, clearance_scores_reference,
                                        clearance_table)
    from push_planner.policies import plan_push
    from push_planner.scene import PlannerConfig
    config = PlannerConfig()
    directions = unit_directions(config.n_directions)
    figures = {'load_average_1min': round(os.getloadavg()[0], 2)}
    for name, scene in scenes(args.seed, args.vertices).items():
        footprints = [o.footprint for o in scene.objects]
        half = scene.bin.half_extents
        room = clearance_table(footprints, half, directions)
        travel = np.clip(np.minimum(room - 0.002,
                                    config.push_length - config.approach_clearance), 0.0, None)
        fast, a = best_of(lambda: clearance_scores(footprints, half, directions, travel),
                          args.repeats)
        figures[f'{name}_scores_ms'] = round(fast * 1e3, 2)
        if args.no_reference:
            print(f'{name}: clearance_scores {fast * 1e3:.1f} ms')
        else:
            ref_repeats = 1 if len(footprints) > args.skip_reference_above else args.repeats
            slow, b = best_of(lambda: clearance_scores_reference(
                footprints, half, directions, travel), ref_repeats)
            figures[f'{name}_reference_ms'] = round(slow * 1e3, 2)
            figures[f'{name}_speedup'] = round(slow / fast, 1)
            figures[f'{name}_max_difference'] = float(np.abs(a - b).max())
            print(f'{name}: clearance_scores {fast * 1e3:.1f} ms, reference '
                  f'{slow * 1e3:.1f} ms ({slow / fast:.1f}x), largest difference '
                  f'{np.abs(a - b).max():.3g}')
        both = np.vstack([unit_directions(16), -unit_directions(16)])
        quick, t = best_of(lambda: clearance_table(footprints, half, both), args.repeats)
        direct, u = best_of(lambda: clearance_table(footprints, half, both, every_pair=True),
                            1 if len(footprints) > args.skip_reference_above else args.repeats)
        figures[f'{name}_table_ms'] = round(quick * 1e3, 2)
        figures[f'{name}_table_every_pair_ms'] = round(direct * 1e3, 2)
        figures[f'{name}_table_speedup'] = round(direct / quick, 1)
        figures[f'{name}_table_equal'] = bool(np.array_equal(t, u))
        print(f'{name}: clearance_table {quick * 1e3:.1f} ms, every pair {direct * 1e3:.1f} ms '
              f'({direct / quick:.1f}x), equal to the bit: {np.array_equal(t, u)}')
        for policy in POLICIES:
            start = time.perf_counter()
            result = plan_push(scene, policy, config, np.random.default_rng(0))
            took = time.perf_counter() - start
            figures[f'{name}_{policy}_ms'] = round(took * 1e3, 1)
            print(f'  {policy}: {took * 1e3:.1f} ms ({type(result).__name__})')
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
