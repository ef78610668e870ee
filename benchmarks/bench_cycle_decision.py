"""Benchmark: one cell-cycle decision through the graph (scene in, action chosen).

Starts, in a private ROS domain, the graph ``make demo`` runs (``driver_node`` sim,
``segmentation_node``, ``grasp_quality_node``, ``planner_node``, each with its installed
config), loads each committed hard heap (``scripts/demo_heaps``), takes the segmented
scene of its cloud, then times, from a separate rclpy client, what ``cell_cycle_node``
does per step in threshold mode (``push_cell.decision``): ``/evaluate_grasps`` on the
scene, the decision, and ``/plan_push`` (boundary_shear) when Q_o* is at or below the
threshold. Motion is excluded. ``--repeats`` decisions per heap (default 5: 25 in all).

Figures: the median and p90 of the decision in ms, the median of its two service calls,
and the ratio of the median to the 200 ms target (issue 12). The baseline run in this
process is the decision rule alone (``push_cell.decision``), timed on the same Q_o*
values. The last line printed is one JSON object.

Usage: ``python benchmarks/bench_cycle_decision.py [--repeats 5] [--width 640 --height 480]``.
"""

import argparse
import json
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'scripts'))

from demo import Client, config_file, HEAPS  # noqa: E402, I100
from graph_launch import Graph  # noqa: E402

TARGET_MS = 200.0
POLICY = 'boundary_shear'
THRESHOLD = 0.5


def scene_of_heap(client, path):
    """Load the heap file into the driver; the segmented scene of its cloud."""
    from std_srvs.srv import Trigger
    client.set_params('driver_node', heap_file=str(path))
    n_scenes = len(client.scenes)
    loaded = client.call(Trigger, '/load_heap', Trigger.Request(), timeout=120.0)
    if not loaded.success:
        raise RuntimeError(f'/load_heap failed: {loaded.message}')
    deadline = time.monotonic() + 60.0
    while len(client.scenes) <= n_scenes and time.monotonic() < deadline:
        try:
            client.spin_until(lambda: len(client.scenes) > n_scenes, 3.0, 'a scene')
        except TimeoutError:
            client.call(Trigger, '/capture', Trigger.Request())
    if len(client.scenes) <= n_scenes:
        raise TimeoutError(f'no scene of {path.name}')
    return client.scenes[-1]


def decide(client, scene):
    """One threshold-mode decision as cell_cycle_node makes it; (action, times s)."""
    from push_cell import decision as dec
    from push_interfaces.srv import EvaluateGrasps, PlanPush
    t0 = time.perf_counter()
    quality = client.call(EvaluateGrasps, '/evaluate_grasps',
                          EvaluateGrasps.Request(scene=scene))
    t1 = time.perf_counter()
    if not quality.success:
        raise RuntimeError(f'/evaluate_grasps refused the scene: {quality.message}')
    q = min(max(float(quality.overall_quality), 0.0), 1.0)
    choice = dec.before_planning(q, 'threshold', THRESHOLD)
    plan_s = None
    if choice.action == 'consider_push':
        plan = client.call(PlanPush, '/plan_push', PlanPush.Request(policy=POLICY,
                                                                    scene=scene))
        plan_s = time.perf_counter()
        choice = dec.after_planning(q, 'threshold', plan.success, None, plan.message)
        plan_s -= t1
    return choice.action, q, time.perf_counter() - t0, t1 - t0, plan_s


def rule_alone_us(qualities, repeats=2000):
    """The decision rule in this process on the same Q_o* (the baseline), us per call."""
    from push_cell import decision as dec
    t0 = time.perf_counter()
    for _ in range(repeats):
        for q in qualities:
            choice = dec.before_planning(q, 'threshold', THRESHOLD)
            if choice.action == 'consider_push':
                dec.after_planning(q, 'threshold', True)
    return (time.perf_counter() - t0) / (repeats * len(qualities)) * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=5, help='decisions per heap')
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    args = parser.parse_args(argv)
    heaps = sorted(HEAPS.glob('heap_*.json'))
    figures = {'cpus': os.cpu_count(), 'load_average_1min': round(os.getloadavg()[0], 2),
               'heaps': len(heaps), 'repeats': args.repeats}
    with tempfile.TemporaryDirectory() as log_dir, Graph(log_dir) as graph:
        graph.start('yumi_driver_sim', 'driver_node', params={
            'mode': 'sim', 'heap_file': str(heaps[0]), 'width': args.width,
            'height': args.height},
            ros_args=['--params-file', config_file('yumi_driver_sim', 'cell.yaml')])
        graph.start('push_perception', 'segmentation_node', ros_args=[
            '--params-file', config_file('push_perception', 'segmentation.yaml')])
        graph.start('grasp_quality', 'grasp_quality_node', ros_args=[
            '--params-file', config_file('grasp_quality', 'grasp_quality.yaml')])
        graph.start('push_planner', 'planner_node', ros_args=[
            '--params-file', config_file('push_planner', 'planner.yaml')])
        graph.use_in_this_process()
        client = Client(graph.domain_id)
        try:
            scenes = [scene_of_heap(client, path) for path in heaps]
            decide(client, scenes[0])                           # warm-up
            rows = [decide(client, scene) for _ in range(args.repeats) for scene in scenes]
        finally:
            client.close()
    total = np.array([r[2] for r in rows]) * 1e3
    evaluate = np.array([r[3] for r in rows]) * 1e3
    plan = np.array([r[4] for r in rows if r[4] is not None]) * 1e3
    figures.update(
        decisions=len(rows), pushes_chosen=sum(r[0] == 'push' for r in rows),
        objects_per_scene=[len(s.objects) for s in scenes],
        decision_p50_ms=round(float(np.median(total)), 1),
        decision_p90_ms=round(float(np.percentile(total, 90)), 1),
        evaluate_grasps_p50_ms=round(float(np.median(evaluate)), 1),
        plan_push_p50_ms=round(float(np.median(plan)), 1) if len(plan) else None,
        plans=len(plan),
        rule_alone_us=round(rule_alone_us([r[1] for r in rows]), 2))
    figures['decision_p50_over_target'] = round(figures['decision_p50_ms'] / TARGET_MS, 3)
    print(f'one decision through the graph (scene in, action chosen; {len(rows)} decisions '
          f'on {len(heaps)} demo heaps): median {figures["decision_p50_ms"]:.1f} ms, p90 '
          f'{figures["decision_p90_ms"]:.1f} ms = {figures["decision_p50_over_target"]:.2f} '
          f'x the {TARGET_MS:.0f} ms target; /evaluate_grasps median '
          f'{figures["evaluate_grasps_p50_ms"]:.1f} ms, /plan_push median '
          f'{figures["plan_push_p50_ms"]} ms ({len(plan)} plans); the rule alone '
          f'{figures["rule_alone_us"]:.2f} us in this process', flush=True)
    print(json.dumps(figures))


if __name__ == '__main__':
    main()
