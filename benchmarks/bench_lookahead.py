"""Planning time of sim_lookahead against boundary shear, and where its time goes.

Scenarios come from Algorithm 1 (``push_experiment``'s dataset, master seed 0, heaps
0..N-1, ground-truth state). For each, the same process plans with ``boundary_shear``
(the baseline), with ``sim_lookahead`` as planner_node serves it (its default
``lookahead_workers`` 2: this process and one helper) and with ``sim_lookahead`` in
one process, then replays sim_lookahead's stages by hand: candidate generation (the
five policies and the best finger_clearance pushes), the forward model's load, one
prediction per candidate and friction, and one grasp-quality evaluation per
prediction. Prints medians, one line per heap with the chosen push of both
sim_lookahead runs (they must be the same push, bit for bit), and, as its last line, a
JSON object with ``median_ms_sim_lookahead`` (planner_node's), ``median_ms_boundary_shear``,
``ratio``, ``median_ms_sim_lookahead_one_process`` and ``same_choices``.

    python benchmarks/bench_lookahead.py [--heaps N]
"""

import argparse
import json
import time

import numpy as np
from push_experiment import rollout, runner
from push_experiment.config import StudyConfig
from push_experiment.dataset import generate_scenario
from push_lookahead import parallel
from push_lookahead import policies as ours
from push_planner.planner_node import PlannerNodeParams
from push_planner.policies import plan_push, PlanContext


def median(values) -> float:
    return float(np.median(values)) if len(values) else float('nan')


def time_stages(scene, planner, stats: dict) -> None:
    """Plan ``scene`` with both policies, then time sim_lookahead's stages one by one."""
    from dataclasses import replace
    node = replace(planner, lookahead_workers=PlannerNodeParams().lookahead_workers)
    one = replace(planner, lookahead_workers=1)
    chosen = {}
    for key, name, config in (('boundary_shear', 'boundary_shear', planner),
                              ('sim_lookahead', 'sim_lookahead', node),
                              ('sim_lookahead_one_process', 'sim_lookahead', one)):
        start = time.perf_counter()
        chosen[key] = plan_push(scene, name, config, np.random.default_rng(0))
        stats[key].append(1e3 * (time.perf_counter() - start))
    a, b = chosen['sim_lookahead'], chosen['sim_lookahead_one_process']
    same = (np.array_equal(a.start, b.start) and np.array_equal(a.end, b.end)
            and a.object_id == b.object_id and a.score == b.score)
    stats['same'].append(bool(same))
    print(f'  heap {len(stats["same"]) - 1}: object {a.object_id}, start '
          f'{np.round(a.start, 4).tolist()}, end {np.round(a.end, 4).tolist()}, predicted '
          f'Q_o* {a.score:.4f}; one process: {"the same push" if same else "ANOTHER PUSH"}',
          flush=True)
    start = time.perf_counter()
    context = PlanContext(scene, planner)
    plans = ours.lookahead_candidates(context, np.random.default_rng(0),
                                      ours.SIM_LOOKAHEAD_POLICIES, ours.SIM_LOOKAHEAD_TOP)
    stats['candidates'].append(1e3 * (time.perf_counter() - start))
    model = ours.shared_forward_model()
    start = time.perf_counter()
    model.load(scene, planner.pusher)
    stats['load'].append(1e3 * (time.perf_counter() - start))
    for plan in plans:
        for mu in ours.SIM_LOOKAHEAD_FRICTIONS:
            start = time.perf_counter()
            transforms = model.predict(plan.start, plan.end, mu)
            stats['predict'].append(1e3 * (time.perf_counter() - start))
            start = time.perf_counter()
            ours.simulated_quality(scene, transforms)
            stats['quality'].append(1e3 * (time.perf_counter() - start))
    stats['n_candidates'].append(len(plans))
    stats['objects'].append(len(scene.objects))


def report(stats: dict) -> None:
    """Print the medians and the JSON summary line."""
    base, look = median(stats['boundary_shear']), median(stats['sim_lookahead'])
    alone = median(stats['sim_lookahead_one_process'])
    print(f'{len(stats["objects"])} scenarios, median {median(stats["objects"]):.0f} objects, '
          f'median {median(stats["n_candidates"]):.0f} candidates x '
          f'{len(ours.SIM_LOOKAHEAD_FRICTIONS)} frictions')
    print(f'boundary_shear plan: median {base:.1f} ms')
    print(f'sim_lookahead plan : median {look:.0f} ms ({look / base:.0f}x boundary_shear), '
          f'{PlannerNodeParams().lookahead_workers} processes (planner_node)')
    print(f'  in one process   : median {alone:.0f} ms; the same pushes: {all(stats["same"])}')
    print(f'  candidates {median(stats["candidates"]):.0f} ms, world build '
          f'{median(stats["load"]):.0f} ms, one prediction {median(stats["predict"]):.0f} ms, '
          f'one quality evaluation {median(stats["quality"]):.0f} ms')
    print(json.dumps({'median_ms_sim_lookahead': round(look, 1),
                      'median_ms_boundary_shear': round(base, 2),
                      'ratio': round(look / base, 1),
                      'median_ms_sim_lookahead_one_process': round(alone, 1),
                      'same_choices': all(stats['same']),
                      'median_ms_predict': round(median(stats['predict']), 1),
                      'median_ms_quality': round(median(stats['quality']), 1),
                      'median_ms_load': round(median(stats['load']), 1),
                      'median_ms_candidates': round(median(stats['candidates']), 1),
                      'median_candidates': median(stats['n_candidates']),
                      'scenarios': len(stats['objects'])}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=6)
    args = parser.parse_args()
    config = StudyConfig(policies=('boundary_shear', 'sim_lookahead'))
    world = rollout.StudyWorld(config)
    stats = {k: [] for k in ('boundary_shear', 'sim_lookahead', 'sim_lookahead_one_process',
                             'candidates', 'load', 'predict', 'quality', 'n_candidates',
                             'objects', 'same')}
    parallel.warm_up(PlannerNodeParams().lookahead_workers)  # planner_node's helpers, started
    try:
        for task in runner.heap_tasks(args.heaps, 0):
            scenario, _ = generate_scenario(task.heap_id, task.seed, config, world.cell)
            if scenario is None:
                continue
            world.cell.restore(scenario.state)
            objects = world.cell.ground_truth(with_touches=False)
            scene = rollout.scene_from_ground_truth(objects, scenario.state.bin_size)
            time_stages(scene, rollout.planner_config(config, 0), stats)
    finally:
        world.close()
        parallel.shutdown()
    report(stats)


if __name__ == '__main__':
    main()
