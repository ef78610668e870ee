"""Grasp trials: predicted robust quality against grasps executed in the simulated cell.

For heaps drawn as Algorithm 1 draws them (``push_experiment.dataset.
generate_scenario`` with the study's ``StudyConfig``: random_urdfs 000..799 and the
generated shapes, never 800..999), the saved heap is evaluated on its ground-truth
meshes with ``grasp_quality.evaluate.evaluate_mesh_scene`` (the study's grasps per
object and perturbation samples, the study's seed key ``Scenario.quality_key``), and
every object's best parallel-jaw and best suction grasp (qualities across the range:
the heap's occluded and free objects) is executed with
``yumi_driver_sim.grasp_execution.execute_grasp`` on the heap restored exactly. One
CSV row per grasp; then per gripper the reliability bins (10 equal-width), ECE and
Brier score (``grasp_quality.calibration``).

::

    python scripts/grasp_trials.py --heaps 20 --out /tmp/grasp_trials.csv \\
        --summary /tmp/grasp_trials.json
"""

import argparse
import csv
import json
import multiprocessing
import sys
import time

from grasp_quality.calibration import calibration_summary
from grasp_quality.evaluate import evaluate_mesh_scene, QualityParams
from grasp_quality.scene import MeshObject
import numpy as np
from push_experiment.config import StudyConfig
from push_experiment.dataset import attempt_seed, generate_scenario, sample_camera_pose
from push_experiment.rollout import StudyWorld
from push_experiment.runner import heap_seed
from yumi_driver_sim.grasp_execution import execute_grasp, GRASP_KINDS
from yumi_driver_sim.sim_cell import SimCell, SimConfig

COLUMNS = ('gripper', 'predicted_quality', 'outcome', 'heap_id', 'heap_seed', 'attempt',
           'stage',
           'object_id', 'object_kind', 'urdf_index', 'n_objects', 'phase', 'rise',
           'contact_stop', 'sealed', 'message', 'exec_wall_s', 'sim_s')


def heap_grasps(cell: SimCell, config: StudyConfig, key) -> list:
    """Every object's best grasp of each kind on the cell's heap (ground-truth meshes)."""
    objects = cell.ground_truth(with_touches=False)
    items = [MeshObject(mesh=o.mesh, pose=np.eye(4), mass=float(o.mass),
                        center_of_mass=np.asarray(o.com, dtype=np.float64),
                        object_id=int(o.id)) for o in objects]
    params = QualityParams(grasps_per_object=int(config.grasps_per_object),
                           num_samples=int(config.quality_samples),
                           max_best_grasps=2 * len(items) + 1)
    result = evaluate_mesh_scene(items, tuple(cell.config.bin.size), params,
                                 np.random.default_rng(key))
    return list(result.best_grasps)


def start_state(scenario, cell: SimCell, config: StudyConfig):
    """The heap of the scenario's attempt as dropped, before Algorithm 1's first grasp.

    Redraws line 1 of Algorithm 1 from the attempt's seed exactly as
    ``generate_scenario`` does (heap size, camera pose, sim seed) and loads it on
    ``cell`` (the study's cell), returning its state.
    """
    rng = np.random.default_rng(attempt_seed(scenario.seed, scenario.attempt))
    lo, hi = config.n_objects_range
    n_objects = int(rng.integers(lo, hi + 1))
    sample_camera_pose(rng, config.camera_jitter)
    sim_seed = int(rng.integers(0, 2**31 - 1))
    return cell.load_heap(sim_seed, n_objects)


def trial_rows(scenario, state, stage: str, key, cell: SimCell, config: StudyConfig
               ) -> list[dict]:
    """Execute the grasps of heap ``state``, each on the heap restored exactly."""
    cell.restore(state)
    grasps = heap_grasps(cell, config, key)
    rows = []
    for g in grasps:
        cell.restore(state)
        spec = cell.specs[g.object_id]
        start = time.perf_counter()
        out = execute_grasp(cell, g.kind, g.position, g.rotation, g.width, g.object_id,
                            settle=False)
        rows.append({'gripper': g.kind, 'predicted_quality': round(float(g.quality), 6),
                     'outcome': int(out.success), 'heap_id': scenario.heap_id,
                     'heap_seed': scenario.seed, 'attempt': scenario.attempt,
                     'stage': stage, 'object_id': g.object_id, 'object_kind': spec.kind,
                     'urdf_index': spec.index, 'n_objects': len(state.objects),
                     'phase': out.phase, 'rise': round(out.rise, 5),
                     'contact_stop': int(out.contact_stop), 'sealed': int(out.sealed),
                     'message': out.message,
                     'exec_wall_s': round(time.perf_counter() - start, 4),
                     'sim_s': round(out.duration, 4)})
    return rows


def heap_rows(scenario, world: StudyWorld, cell: SimCell, config: StudyConfig) -> list:
    """Grasps of the heap as dropped ('start', Algorithm 1's seed key of its first
    evaluation) and as saved ('saved', ``Scenario.quality_key``)."""
    first = start_state(scenario, world.cell, config)
    rows = trial_rows(scenario, first, 'start',
                      [attempt_seed(scenario.seed, scenario.attempt), 0], cell, config)
    return rows + trial_rows(scenario, scenario.state, 'saved', scenario.quality_key,
                             cell, config)


def summarise(rows: list[dict]) -> dict:
    """Per gripper: ``calibration_summary`` of predicted quality against outcome."""
    out = {}
    for kind in GRASP_KINDS:
        mine = [r for r in rows if r['gripper'] == kind]
        if mine:
            out[kind] = calibration_summary([r['predicted_quality'] for r in mine],
                                            [r['outcome'] for r in mine])
    return out


_WORLD = {}


def heap_task(index: int, master_seed: int) -> dict:
    """Heap ``index`` of ``master_seed``: Algorithm 1, then its grasp trials.

    One study cell and one execution cell per process (kept between tasks).
    Returns ``index``, ``rows``, ``generate_s``, ``trials_s`` and ``reason`` ('' or why
    there is no scenario).
    """
    if not _WORLD:
        _WORLD['config'] = StudyConfig()
        _WORLD['world'] = StudyWorld(_WORLD['config'])
        _WORLD['cell'] = SimCell(SimConfig(with_robot=False, noise=False,
                                           objects=_WORLD['world'].cell.config.objects))
    config, world, cell = _WORLD['config'], _WORLD['world'], _WORLD['cell']
    t0 = time.perf_counter()
    scenario, _ = generate_scenario(index, heap_seed(master_seed, index), config, world.cell)
    t1 = time.perf_counter()
    if scenario is None:
        return {'index': index, 'rows': [], 'generate_s': t1 - t0, 'trials_s': 0.0,
                'reason': 'every attempt was discarded'}
    rows = heap_rows(scenario, world, cell, config)
    return {'index': index, 'rows': rows, 'generate_s': t1 - t0,
            'trials_s': time.perf_counter() - t1, 'reason': ''}


def _task(args):
    return heap_task(*args)


def run(n_heaps: int, master_seed: int, out_csv: str, max_grasps: int, first: int = 0,
        workers: int = 1, stream=sys.stderr) -> tuple[list[dict], dict]:
    """Heaps ``first .. first + n_heaps - 1`` (in order, ``workers`` processes); rows
    are written to ``out_csv`` as heaps finish, until ``max_grasps`` rows."""
    tasks = [(i, master_seed) for i in range(int(first), int(first) + int(n_heaps))]
    rows, timing = [], {'generate_s': 0.0, 'trials_s': 0.0}
    start = time.perf_counter()
    pool = multiprocessing.Pool(workers) if workers > 1 else None
    results = pool.imap(_task, tasks) if pool else map(_task, tasks)
    try:
        with open(out_csv, 'w', newline='') as f:
            writer = csv.DictWriter(f, COLUMNS)
            writer.writeheader()
            for res in results:
                timing['generate_s'] += res['generate_s']
                timing['trials_s'] += res['trials_s']
                writer.writerows(res['rows'])
                f.flush()
                rows += res['rows']
                ok = sum(r['outcome'] for r in res['rows'])
                print(f"heap {res['index']}: {len(res['rows'])} grasps, {ok} picked "
                      f"({len(rows)} in all) {res['reason']}", file=stream)
                if len(rows) >= max_grasps:
                    break
    finally:
        if pool:
            pool.terminate()
    exec_s = sum(r['exec_wall_s'] for r in rows)
    timing.update({'grasps': len(rows), 'exec_s': exec_s, 'wall_s': time.perf_counter() - start,
                   'grasps_per_s': len(rows) / exec_s if exec_s else float('nan')})
    return rows, timing


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=20)
    parser.add_argument('--seed', type=int, default=2018, help='master seed of the heaps')
    parser.add_argument('--first', type=int, default=0, help='index of the first heap')
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--max-grasps', type=int, default=10 ** 9)
    parser.add_argument('--out', default='/tmp/grasp_trials.csv')
    parser.add_argument('--summary', default='/tmp/grasp_trials.json')
    args = parser.parse_args(argv)
    rows, timing = run(args.heaps, args.seed, args.out, args.max_grasps, args.first,
                       args.workers)
    summary = {'timing': timing, 'grippers': summarise(rows)}
    with open(args.summary, 'w') as f:
        json.dump(summary, f, indent=1)
    for kind, s in summary['grippers'].items():
        print(f"{kind}: n {s['n']}, success {s['success_rate']:.3f}, mean predicted "
              f"{s['mean_predicted']:.3f}, ECE {s['ece']:.3f}, Brier {s['brier']:.3f}")
    print(f"executed {timing['grasps']} grasps in {timing['exec_s']:.1f} s "
          f"({timing['grasps_per_s']:.1f} grasps/s); heap generation "
          f"{timing['generate_s']:.1f} s, evaluation + execution (restores included) "
          f"{timing['trials_s']:.1f} s, wall {timing['wall_s']:.1f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
