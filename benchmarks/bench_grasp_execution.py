"""Benchmark of grasps executed in the simulated cell (push_sim.grasp_execution).

On a few seeded 10-object heaps, every object's best parallel-jaw and suction grasp
(``grasp_quality.evaluate.evaluate_mesh_scene`` on the ground truth, outside the
timings) is executed on the heap restored exactly (``SimCell.restore``, timed
separately). Prints the median wall time per grasp and gripper, the simulated seconds
per grasp and the real-time factor (simulated / wall seconds), and the throughput the
calibration gets (grasps per second, restore included). Then the same grasps again on
the same restored heaps with driver_node's default place point (carry, release, return
in the output area, :mod:`push_sim.grasp_place`): median wall time per gripper and per
picked grasp with and without the carry, and how many held objects the carry dropped.
The last line is one JSON object.

    python benchmarks/bench_grasp_execution.py [--heaps N]
"""

import argparse
import json
import statistics
import time

from grasp_quality.evaluate import evaluate_mesh_scene, QualityParams
from grasp_quality.scene import MeshObject
import numpy as np
from push_sim.grasp_execution import execute_grasp
from push_sim.sim_cell import SimCell, SimConfig
from yumi_motion.grasp_motion import DEFAULT_PLACE_POSE


def best_grasps(cell, seed):
    objects = cell.ground_truth(with_touches=False)
    items = [MeshObject(o.mesh, np.eye(4), float(o.mass), np.asarray(o.com), int(o.id))
             for o in objects]
    params = QualityParams(max_best_grasps=2 * len(items) + 1)
    return evaluate_mesh_scene(items, tuple(cell.config.bin.size), params,
                               np.random.default_rng(seed)).best_grasps


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--heaps', type=int, default=3)
    args = parser.parse_args()
    wall = {'parallel_jaw': [], 'suction': []}
    placed_wall = {'parallel_jaw': [], 'suction': []}
    picked_wall, carried_wall, dropped = [], [], 0
    sim, restore, picked = [], [], 0
    with SimCell(SimConfig(with_robot=False, noise=False)) as cell:
        for seed in range(1, args.heaps + 1):
            state = cell.load_heap(seed, 10)
            grasps = best_grasps(cell, seed)
            for g in grasps:
                start = time.perf_counter()
                cell.restore(state)
                mid = time.perf_counter()
                out = execute_grasp(cell, g.kind, g.position, g.rotation, g.width,
                                    g.object_id, settle=False)
                end = time.perf_counter()
                restore.append(mid - start)
                wall[g.kind].append(end - mid)
                sim.append(out.duration)
                picked += out.success
                cell.restore(state)
                mid = time.perf_counter()
                carried = execute_grasp(cell, g.kind, g.position, g.rotation, g.width,
                                        g.object_id, settle=False,
                                        place=DEFAULT_PLACE_POSE[:3])
                placed_wall[g.kind].append(time.perf_counter() - mid)
                if out.success:
                    picked_wall.append(wall[g.kind][-1])
                    carried_wall.append(placed_wall[g.kind][-1])
                    dropped += not carried.success
            print(f'heap {seed}: {len(grasps)} grasps, {len(state.objects)} objects')
    every = wall['parallel_jaw'] + wall['suction']
    total = sum(every) + sum(restore)
    figures = {
        'grasps': len(every), 'picked': picked,
        'jaw_ms': round(1000 * statistics.median(wall['parallel_jaw']), 1)
        if wall['parallel_jaw'] else None,
        'suction_ms': round(1000 * statistics.median(wall['suction']), 1)
        if wall['suction'] else None,
        'restore_ms': round(1000 * statistics.median(restore), 1),
        'sim_s_per_grasp': round(statistics.median(sim), 2),
        'real_time_factor': round(sum(sim) / sum(every), 1),
        'grasps_per_s': round(len(every) / total, 2),
        'jaw_place_ms': round(1000 * statistics.median(placed_wall['parallel_jaw']), 1)
        if placed_wall['parallel_jaw'] else None,
        'suction_place_ms': round(1000 * statistics.median(placed_wall['suction']), 1)
        if placed_wall['suction'] else None,
        'picked_ms': round(1000 * statistics.median(picked_wall), 1) if picked_wall else None,
        'picked_place_ms': round(1000 * statistics.median(carried_wall), 1)
        if carried_wall else None,
        'carry_dropped': dropped,
    }
    print(f"jaw {figures['jaw_ms']} ms, suction {figures['suction_ms']} ms, restore "
          f"{figures['restore_ms']} ms per grasp (median); {figures['real_time_factor']}x "
          f"real time; {figures['grasps_per_s']} grasps/s with restore")
    print(f"with the place point: jaw {figures['jaw_place_ms']} ms, suction "
          f"{figures['suction_place_ms']} ms; a picked grasp {figures['picked_ms']} ms "
          f"without, {figures['picked_place_ms']} ms with the carry (median); the carry "
          f'dropped {dropped} of {picked} held objects')
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
