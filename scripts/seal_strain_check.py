"""How well the points model's seal estimates the simulated cup's own test (issue 24).

On fit heaps of the calibration (``push_experiment.grasp_calibration``, the heap as
first dropped, observed as the cell observes it), every object's suction candidates
(``grasp_quality.observed.sample_suction_grasps``) are judged twice without noise:

- estimated from the observed points (``observed.seal_tests``): the tests of the
  model's seal; spring strain on the local quadric (``observed.quadric_patches``), on
  the rim cast onto the cell surface (``observed.project_rim``, the first pass's test)
  and the model's (the smaller of the two, ``observed.seal_strain_estimate``);
- true: the simulated cup's rays (``push_sim.suction_seal.ring_rays``) cast on the
  heap's meshes from the candidate's contact along its approach, judged by
  ``seal_from_ring`` (strain, flatness, every ray on one object).

Writes per-estimator correlations with the true strain, the seal decision's agreement
(true/false positives, and which of the model's tests reject the true seals it misses)
and the AUC of each estimated strain for the true seal.

    python scripts/seal_strain_check.py --heaps 30 --first 400 --out FILE
    python scripts/seal_strain_check.py --heap-files scripts/demo_heaps/heap_2.json --out FILE

A heap file is observed as ``observed_rejections.py`` observes it (frame seed [7, 0],
candidates seeded 0).
"""

import argparse
import json
import pathlib

import numpy as np


def candidates_and_truth(cell, objects, params, rng):
    """Rows (dicts) of every suction candidate: estimated and true strain, flatness,
    seal."""
    from grasp_quality import observed
    from grasp_quality.heightmap import HeightMap
    import pybullet
    from push_sim.suction_seal import ring_rays, seal_from_ring, SealParams
    g = params.suction
    hm = HeightMap([o.points for o in objects], None, tuple(cell.config.bin.size),
                   params.heightmap)
    seal_params = SealParams()
    bodies = set(cell.bodies.values())
    rows = []
    for k in range(len(objects)):
        c = observed.sample_suction_grasps(hm, k, g, 40, rng)
        if len(c) == 0:
            continue
        t = observed.seal_tests(hm, k, c.positions, c.frames, g)
        model = t['covered'] & t['fitted'] & t['smooth'] & t['flat'] & t['strain_ok']
        for i in range(len(c)):
            starts, ends = ring_rays(c.positions[i], c.frames[i], g, seal_params)
            rays = pybullet.rayTestBatch(starts.tolist(), ends.tolist(),
                                         physicsClientId=cell.client)
            target = rays[0][0]
            if target not in bodies:
                continue
            truth = seal_from_ring(np.array([r[3] for r in rays]),
                                   np.array([r[0] == target for r in rays]), c.frames[i],
                                   g, seal_params)
            rows.append({'quadric_strain': float(t['quadric_strain'][i]),
                         'rim_strain': float(t['rim_strain'][i]),
                         'model_strain': float(t['strain'][i]),
                         'model_seal': bool(model[i]),
                         **{name: bool(t[name][i]) for name in
                            ('covered', 'fitted', 'smooth', 'flat', 'strain_ok')},
                         'true_strain': truth.strain, 'true_flatness': truth.flatness,
                         'true_seal': bool(truth.sealed)})
    return rows


def summarise(rows) -> dict:
    from grasp_quality.calibration import roc_auc
    true = np.array([r['true_seal'] for r in rows])
    ts = np.array([r['true_strain'] for r in rows])
    ok = np.isfinite(ts)
    out = {'candidates': len(rows), 'true_seals': int(true.sum()),
           'model_seal_true_positive': int(sum(r['model_seal'] and r['true_seal']
                                               for r in rows)),
           'model_seal_false_positive': int(sum(r['model_seal'] and not r['true_seal']
                                                for r in rows)),
           'model_seal_false_negative': int(sum(not r['model_seal'] and r['true_seal']
                                                for r in rows))}
    missed = [r for r in rows if r['true_seal'] and not r['model_seal']]
    out['false_negative_failing'] = {t: int(sum(not r[t] for r in missed))
                                     for t in ('covered', 'fitted', 'smooth', 'flat',
                                               'strain_ok')}
    for name in ('quadric_strain', 'rim_strain', 'model_strain'):
        v = np.array([r[name] for r in rows])
        fin = ok & np.isfinite(v)
        out[name] = {
            'pearson_with_true_strain': float(np.corrcoef(v[fin], ts[fin])[0, 1]),
            'median_minus_true': float(np.median(v[fin] - ts[fin])),
            'auc_for_true_seal': roc_auc(1.0 - np.clip(v, 0.0, 1.0), true.astype(float)),
            'below_limit_and_true_seal': int(np.sum((v <= 0.1) & true)),
            'below_limit_and_no_true_seal': int(np.sum((v <= 0.1) & ~true))}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=30)
    parser.add_argument('--first', type=int, default=400)
    parser.add_argument('--seed', type=int, default=2026)
    parser.add_argument('--out', required=True)
    parser.add_argument('--rows', help='also write every candidate row (JSON lines)')
    parser.add_argument('--heap-files', nargs='*', default=[],
                        help='heap files (scripts/demo_heaps) instead of fit heaps')
    args = parser.parse_args(argv)
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from push_experiment import grasp_calibration as gc
    from push_experiment.dataset import attempt_seed, generate_scenario
    from push_experiment.runner import heap_seed
    from push_sim.heap import HeapState
    world, cell = gc._world()
    config, _ = gc.phase_settings('heldout')
    rows = []
    for path in args.heap_files:
        cell.restore(HeapState.from_dict(json.loads(pathlib.Path(path).read_text())['state']))
        params = gc.observed_params(cell, GraspQualityNodeParams().quality_params())
        objects, _ = gc.observed_objects(cell, [7, 0], params)
        rows += candidates_and_truth(cell, objects, params, np.random.default_rng(0))
    for index in range(args.first, args.first + args.heaps * (not args.heap_files)):
        scenario, _ = generate_scenario(index, heap_seed(args.seed, index), config,
                                        world.cell)
        if scenario is None:
            continue
        state = gc.start_state(scenario, world.cell, config)
        key = [attempt_seed(scenario.seed, scenario.attempt), 0]
        cell.restore(state)
        params = gc.observed_params(cell, GraspQualityNodeParams().quality_params())
        objects, _ = gc.observed_objects(cell, [*key, 7], params)
        rows += candidates_and_truth(cell, objects, params,
                                     np.random.default_rng([*key, 99]))
    heaps = args.heap_files or [args.first, args.first + args.heaps - 1]
    result = {'heaps': heaps, 'master_seed': args.seed,
              'stage': 'start', 'candidates_per_object': 40}
    result.update(summarise(rows))
    if args.rows:
        pathlib.Path(args.rows).write_text(''.join(json.dumps(r) + '\n' for r in rows))
    path = pathlib.Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1) + '\n')
    print(json.dumps(result, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
