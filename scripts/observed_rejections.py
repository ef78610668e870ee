"""Why the points model finds no grasp on a heap: each test's rejections (issue 24).

Loads a heap file (``scripts/demo_heaps/heap_*.json``) on a simulated cell, observes it
as the grasp calibration does (``grasp_calibration.observed_objects``: 3 fused scans,
segmented) and, with grasp_quality_node's defaults, samples every object's jaw and
suction candidates (``grasp_quality.observed``) and counts, at the nominal pose (no
noise), the candidates that fail each test. Tests are counted independently (one
candidate can fail several); ``pass_all`` passes every one, ``robust_q_pos`` has a
robust quality above 0.

    python scripts/observed_rejections.py scripts/demo_heaps/heap_4.json [--out FILE]
"""

import argparse
import json
import pathlib

import numpy as np


def jaw_counts(hm, k, p, rng) -> dict:
    from grasp_quality import observed
    from grasp_quality.force_closure import force_closure_soft_pairs
    g = p.jaw
    c = observed.sample_jaw_grasps(hm, k, g, p.friction, p.grasps_per_object, rng)
    out = {'sampled': len(c)}
    if len(c) == 0:
        return out
    axis = c.frames[:, :2, 0]
    centres = observed.on_floor(c.positions, g)
    cl = observed.close_jaws(hm, centres, axis, g)
    torsion = g.torsional_friction * g.finger_radius
    closure = force_closure_soft_pairs(cl.p1, cl.n1, cl.p2, cl.n2,
                                       np.full(len(c), p.friction), torsion)
    probes = observed.jaw_probes(g, 2 * hm.pitch)
    hit = observed.probes_hit(hm, centres, observed.jaw_frames(axis), probes)
    side = observed.side_height(hm, k, centres, axis, g)
    fails = {'finger_lands': cl.landed, 'closed_empty': cl.empty,
             'contacts_two_objects': (cl.label1 != cl.label2) | (cl.label1 < 0),
             'width_below_min': cl.width < g.min_width, 'force_closure': ~closure,
             'collision': hit, 'no_side_hold': side <= 0.0}
    out.update({name: int(v.sum()) for name, v in fails.items()})
    out['pass_all'] = int((~np.any(list(fails.values()), axis=0)).sum())
    q, _ = observed.jaw_quality(hm, k, c, g, p.friction, p.uncertainty, p.num_samples,
                                p.screen_samples, p.refine_count, rng)
    out['robust_q_pos'] = int((q > 0).sum())
    out['robust_q_max'] = round(float(q.max()), 4)
    return out


def suction_counts(hm, k, p, com, mass, rng) -> dict:
    from grasp_quality import observed
    from grasp_quality.suction import resists_gravity, seal_strain
    g = p.suction
    c = observed.sample_suction_grasps(hm, k, g, p.grasps_per_object, rng)
    out = {'sampled': len(c)}
    if len(c) == 0:
        return out
    t = observed.seal_tests(hm, k, c.positions, c.frames, g)
    fails = {'rim_coverage': ~t['covered'], 'patch_fit': ~t['fitted'],
             'rough': ~t['smooth'], 'flatness': ~t['flat'], 'strain': ~t['strain_ok']}
    cup, shaft = observed.cup_probes(g, 2 * hm.pitch)
    fails['collision'] = (observed.probes_hit(hm, c.positions, c.frames, cup,
                                              np.full(len(c), k))
                          | observed.probes_hit(hm, c.positions, c.frames, shaft))
    fails['gravity_wrench'] = ~resists_gravity(c.positions, c.frames, com, mass,
                                               np.full(len(c), p.friction), g)
    out.update({name: int(v.sum()) for name, v in fails.items()})
    out['pass_all'] = int((~np.any(list(fails.values()), axis=0)).sum())
    out['median_strain'] = round(float(np.median(t['strain'])), 4)
    del seal_strain
    q, _ = observed.suction_quality(hm, k, c, com, mass, g, p.friction, p.uncertainty,
                                    p.num_samples, p.screen_samples, p.refine_count, rng)
    out['robust_q_pos'] = int((q > 0).sum())
    out['robust_q_max'] = round(float(q.max()), 4)
    return out


def heap_counts(path, frame_seed: int = 7) -> dict:
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from grasp_quality.heightmap import HeightMap
    from push_experiment import grasp_calibration as gc
    from push_sim.heap import HeapState
    data = json.loads(pathlib.Path(path).read_text())
    _, cell = gc._world()
    cell.restore(HeapState.from_dict(data['state']))
    p = gc.observed_params(cell, GraspQualityNodeParams().quality_params())
    objects, clusters = gc.observed_objects(cell, [frame_seed, 0], p)
    points = [o.points for o in objects]
    hm = HeightMap(points, None, tuple(cell.config.bin.size), p.heightmap)
    masses, coms = hm.mass_properties(len(points), p.density)
    rows = []
    for k, stream in enumerate(np.random.default_rng(0).spawn(len(objects))):
        jaw_rng, cup_rng = stream.spawn(2)
        rows.append({'object': int(objects[k].object_id), 'points': len(points[k]),
                     'jaw': jaw_counts(hm, k, p, jaw_rng),
                     'suction': suction_counts(hm, k, p, coms[k], max(masses[k], 1e-6),
                                               cup_rng)})
    total = {}
    for gripper in ('jaw', 'suction'):
        keys = {key for r in rows for key in r[gripper] if not key.startswith('robust_q_m')
                and key != 'median_strain'}
        total[gripper] = {key: sum(r[gripper].get(key, 0) for r in rows)
                          for key in sorted(keys)}
    return {'heap': str(path), 'objects_in_heap': len(data['state']['objects']),
            'clusters': clusters, 'total': total, 'objects': rows}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('heaps', nargs='+')
    parser.add_argument('--out')
    args = parser.parse_args(argv)
    result = [heap_counts(h) for h in args.heaps]
    text = json.dumps(result, indent=1) + '\n'
    if args.out:
        pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
