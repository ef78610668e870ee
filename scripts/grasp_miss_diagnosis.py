"""What the simulated gripper hits when an observed grasp misses (issue 24).

Reruns the observed grasps of ``push_experiment.grasp_calibration fit`` (same heaps,
same seeds, same execution error, so the outcomes are the logged ones) and records per
grasp, besides the outcome:

- the execution error drawn (dx, dy, dz, tilt and yaw of the rotation error);
- for a guarded approach that stopped on contact: how far short of the commanded pose
  it stopped, and the gripper part and the body with the largest contact force then
  (part: palm, finger_a, finger_b, cup, shaft; body: target, neighbour, floor, wall);
  the part's face that touched (tip, inner, outer, side);
- after closing (jaws) or sealing (cup): what each part touches, the jaw gap;
- the observed model's verdict at the commanded pose and at the executed pose
  (``observed.jaw_success`` / ``suction_success``): success, collision, finger landed,
  both fingers on the target's label, neither finger meeting anything.

Run on fit heaps only (the held-out heaps of seed 2026 are 1800..2699)::

    python scripts/grasp_miss_diagnosis.py --first 1100 --heaps 100 --workers 2 \
        --out docs/results/grasp_miss_diagnosis/rows_1100_1199.csv
    python scripts/grasp_miss_diagnosis.py --summary ROWS.csv ... --out summary.json
    python scripts/grasp_miss_diagnosis.py --compare LABEL=CSV:FIRST:LAST ... --out c.json
"""

import argparse
import collections
import csv
import json
import multiprocessing
import pathlib
import sys
import time

import numpy as np

COLUMNS = ('heap_id', 'stage', 'grasp_no', 'gripper', 'predicted_quality', 'outcome',
           'failure', 'target_id', 'picked_id', 'dx', 'dy', 'dz', 'tilt', 'yaw',
           'stop_short', 'stop_part', 'stop_face', 'stop_body', 'end_contacts', 'jaw_gap',
           'width', 'tip_z', 'model_ok', 'model_collide', 'model_landed', 'model_probe_hit',
           'model_empty', 'model_same_label', 'exec_ok', 'exec_collide', 'exec_landed',
           'exec_probe_hit', 'exec_empty', 'exec_same_label',
           'px', 'py', 'pz', 'r00', 'r01', 'r02', 'r10', 'r11', 'r12', 'r20', 'r21', 'r22',
           'ex', 'ey', 'ez', 'e00', 'e01', 'e02', 'e10', 'e11', 'e12', 'e20', 'e21', 'e22')
MAX_ID = 1 << 20


def cluster_bodies(cell, objects, rays: int = 40) -> dict:
    """Heap object id under each observed cluster (the body most of a sample of its
    points lie on, seen from the camera); -1 when no object."""
    import pybullet
    eye = np.asarray(cell.sensor_to_bin[:3], dtype=np.float64)
    body_ids = {b: i for i, b in cell.bodies.items()}
    out = {}
    for o in objects:
        pts = o.points[np.linspace(0, len(o.points) - 1, min(rays, len(o.points))
                                   ).astype(int)]
        d = pts - eye
        ends = eye + d * (1.0 + 0.01 / np.linalg.norm(d, axis=1))[:, None]
        hits = pybullet.rayTestBatch([eye.tolist()] * len(pts), ends.tolist(),
                                     physicsClientId=cell.client)
        ids = [body_ids.get(h[0], -1) for h in hits]
        out[int(o.object_id)] = collections.Counter(ids).most_common(1)[0][0]
    return out


def part_of(run, kind: str, link: int, local: np.ndarray, finger_x: float = 0.0
            ) -> tuple[str, str]:
    """Gripper part and face of a contact point ``local`` (grasp frame)."""
    if kind == 'suction':
        g = run.params.suction
        return ('cup' if local[2] >= -g.cup_length - 1e-4 else 'shaft'), (
            'lip' if local[2] > -0.002 else 'side')
    g = run.params.jaw
    if link == -1:
        return 'palm', ('bottom' if local[2] > -g.finger_length + g.finger_radius - 0.003
                        else 'side')
    name = 'finger_a' if link == 0 else 'finger_b'
    if local[2] > g.finger_radius - 0.002:
        return name, 'tip'
    if abs(local[1]) > g.finger_radius - 0.001:
        return name, 'side'
    # Finger a sits on -x and closes along +x: its inner face is on its +x side.
    inward = (local[0] - finger_x) * (1.0 if link == 0 else -1.0)
    return name, 'inner' if inward > 0 else 'outer'


def body_of(cell, target_body, body: int, world: np.ndarray, seen=()) -> str:
    if body == target_body:
        return 'target'
    if body in cell.bodies.values():
        # A neighbour no observed cluster lies on is one the model cannot see.
        return 'neighbour' if body in seen else 'unseen_neighbour'
    if body == cell.bin_body:
        return 'floor' if world[2] < 0.001 else 'wall'
    return 'other'


def contacts(run, kind: str, target_body, seen=()) -> list[tuple]:
    """(force, part, face, body) of every contact of the gripper, largest force first."""
    import pybullet
    pos, quat = pybullet.getBasePositionAndOrientation(run.body, physicsClientId=run.client)
    rot = np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
    # The grasp frame's origin is the body's base (spawned at the grasp position).
    out = []
    for c in pybullet.getContactPoints(run.body, physicsClientId=run.client):
        world = np.asarray(c[5])
        local = rot.T @ (world - np.asarray(pos))
        finger_x = 0.0
        if kind == 'parallel_jaw' and c[3] >= 0:
            link = pybullet.getLinkState(run.body, c[3], physicsClientId=run.client)[0]
            finger_x = float((rot.T @ (np.asarray(link) - np.asarray(pos)))[0])
        part, face = part_of(run, kind, c[3], local, finger_x)
        other = body_of(run.cell, target_body, c[2], np.asarray(c[6]), seen)
        out.append((c[9], part, face, other))
    return sorted(out, key=lambda t: -t[0])


def model_verdict(hm, k, kind, position, rotation, width, params, com, mass) -> dict:
    from grasp_quality import observed
    p = params
    if kind == 'parallel_jaw':
        axis = rotation[:2, 0][None] / max(np.linalg.norm(rotation[:2, 0]), 1e-12)
        centres = observed.on_floor(position[None], p.jaw)
        probes = observed.jaw_probes(p.jaw, 2 * hm.pitch)
        ok, collide = observed.jaw_success(hm, k, position[None], axis,
                                           np.array([p.friction]), p.jaw, probes)
        c = observed.close_jaws(hm, centres, axis, p.jaw)
        hit = observed.probes_hit(hm, centres, observed.jaw_frames(axis), probes)
        return dict(ok=int(ok[0]), collide=int(collide[0]), landed=int(c.landed[0]),
                    probe_hit=int(hit[0]), empty=int(c.empty[0]),
                    same_label=int(c.label1[0] == k and c.label2[0] == k))
    probes = observed.cup_probes(p.suction, 2 * hm.pitch)
    ok, collide = observed.suction_success(hm, k, position[None], rotation[None], com,
                                           mass, np.array([p.friction]), p.suction, probes)
    return dict(ok=int(ok[0]), collide=int(collide[0]), landed='', probe_hit='',
                empty='', same_label='')


def grasp_row(cell, state, g, g_no, key, objects, hm, masses, coms, index, bodies,
              params) -> dict:
    import pybullet
    from push_experiment.grasp_calibration import EXECUTION_ERROR, SOURCES
    from push_sim import grasp_execution as ge
    from push_sim.grasp_gripper import CupRun, JawRun
    from scipy.spatial.transform import Rotation
    cell.restore(state)
    exec_params = ge.GraspExecParams(position_noise=EXECUTION_ERROR[0],
                                     rotation_noise=EXECUTION_ERROR[1])
    grasp = ge.check_grasp(g.kind, g.position, g.rotation, g.width, None,
                           cell.bodies.keys(), exec_params.jaw)
    done = ge._perturbed(grasp, exec_params,
                         np.random.default_rng([*key, SOURCES.index('observed'), g_no]))
    run = (JawRun if g.kind == 'parallel_jaw' else CupRun)(cell, done, exec_params, None)
    target_id = bodies.get(int(g.object_id), -1)
    target_body = cell.bodies.get(target_id)
    seen = {cell.bodies[i] for i in bodies.values() if i in cell.bodies}
    stop = {}

    def hold_here(run=run):
        pos = np.asarray(pybullet.getBasePositionAndOrientation(
            run.body, physicsClientId=run.client)[0])
        stop['short'] = float((done.position - pos) @ done.rotation[:, 2])
        stop['contacts'] = contacts(run, g.kind, target_body, seen)
        type(run)._hold_here(run)
    run._hold_here = hold_here
    try:
        out = run.execute()
        end = contacts(run, g.kind, target_body, seen)
        gap = ''
        if g.kind == 'parallel_jaw':
            q = [pybullet.getJointState(run.body, j, physicsClientId=run.client)[0]
                 for j in (0, 1)]
            gap = round(exec_params.jaw.max_width - sum(q), 5)
    finally:
        run.cleanup()
    err = done.rotation @ grasp.rotation.T
    rotvec = Rotation.from_matrix(err).as_rotvec()
    k = index[int(g.object_id)]
    nominal = model_verdict(hm, k, g.kind, grasp.position, grasp.rotation, g.width, params,
                            coms[k], max(masses[k], 1e-6))
    executed = model_verdict(hm, k, g.kind, done.position, done.rotation, g.width, params,
                             coms[k], max(masses[k], 1e-6))
    first = stop.get('contacts') or [('', '', '', '')]
    row = dict(grasp_no=g_no, gripper=g.kind,
               predicted_quality=round(float(g.quality), 6), outcome=int(out.success),
               failure=out.failure, target_id=target_id,
               picked_id=-1 if run.object_id is None else int(run.object_id),
               dx=done.position[0] - grasp.position[0], dy=done.position[1] - grasp.position[1],
               dz=done.position[2] - grasp.position[2],
               tilt=float(np.hypot(rotvec[0], rotvec[1])), yaw=float(rotvec[2]),
               stop_short=stop.get('short', ''), stop_part=first[0][1],
               stop_face=first[0][2], stop_body=first[0][3],
               end_contacts=';'.join(sorted({f'{c[1]}.{c[2]}:{c[3]}' for c in end})),
               jaw_gap=gap, width=round(float(g.width), 5),
               tip_z=round(float(grasp.position[2] - exec_params.jaw.finger_radius), 5)
               if g.kind == 'parallel_jaw' else '')
    row.update({f'model_{n}': v for n, v in nominal.items()})
    row.update({f'exec_{n}': v for n, v in executed.items()})
    for p, r, pos, rot in (('p', 'r', grasp.position, grasp.rotation),
                           ('e', 'e', done.position, done.rotation)):
        row.update({f'{p}{"xyz"[i]}': round(float(pos[i]), 6) for i in range(3)})
        row.update({f'{r}{i}{j}': round(float(rot[i, j]), 6)
                    for i in range(3) for j in range(3)})
    for n in ('dx', 'dy', 'dz', 'tilt', 'yaw', 'stop_short'):
        if row[n] != '':
            row[n] = round(float(row[n]), 5)
    return row


def heap_rows(index: int, master_seed: int) -> dict:
    from dataclasses import replace
    from grasp_quality.evaluate import evaluate_observed_scene
    from grasp_quality.heightmap import HeightMap
    from push_experiment import grasp_calibration as gc
    from push_experiment.dataset import generate_scenario
    from push_experiment.runner import heap_seed
    world, cell = gc._world()
    config, observed = gc.phase_settings('fit')
    t0 = time.perf_counter()
    scenario, _ = generate_scenario(index, heap_seed(master_seed, index), config, world.cell)
    if scenario is None:
        return {'index': index, 'rows': [], 'seconds': time.perf_counter() - t0}
    size = tuple(cell.config.bin.size)
    rows = []
    for stage, state, key in gc.heap_stages(scenario, world.cell, config):
        key = [int(k) for k in key]
        cell.restore(state)
        params = gc.observed_params(cell, observed)
        objects, _ = gc.observed_objects(cell, [*key, 7], params)
        bodies = cluster_bodies(cell, objects)
        params = replace(params, max_best_grasps=2 * len(objects) + 1)
        result = evaluate_observed_scene(objects, None, size, params,
                                         np.random.default_rng(key))
        hm = HeightMap([o.points for o in objects], None, size, params.heightmap)
        masses, coms = hm.mass_properties(len(objects), params.density)
        index_of = {int(o.object_id): k for k, o in enumerate(objects)}
        for g_no, g in enumerate(result.best_grasps):
            row = grasp_row(cell, state, g, g_no, key, objects, hm, masses, coms,
                            index_of, bodies, params)
            row.update(heap_id=scenario.heap_id, stage=stage)
            rows.append(row)
    return {'index': index, 'rows': rows, 'seconds': time.perf_counter() - t0}


def _bucket(value: float, edges) -> str:
    for lo, hi in zip(edges[:-1], edges[1:]):
        if lo <= value < hi:
            return f'[{lo * 1000:g}, {hi * 1000:g}) mm'
    return 'other'


def summarise(paths) -> dict:
    """Counts of the misses of rows CSVs: per gripper the outcomes of the grasps the
    model passed (rated above 0); for 'collision' the part, face and body the approach
    stopped on and the model's verdict at the executed pose; for 'closed_empty' what
    the parts touch after closing; the jaws' outcomes by the executed tip height (the
    commanded tip plus the error dz)."""
    rows = []
    for path in paths:
        with open(path, newline='') as f:
            rows += [r for r in csv.DictReader(f) if float(r['predicted_quality']) > 0]
    out = {'csv': [str(p) for p in paths], 'grasps': len(rows)}
    for kind in ('parallel_jaw', 'suction'):
        sel = [r for r in rows if r['gripper'] == kind]
        misses = [r for r in sel if r['failure'] == 'collision']
        empty = [r for r in sel if r['failure'] == 'closed_empty']

        def verdict(r):
            if r['exec_collide'] == '1':
                return 'model: collides'
            return 'model: succeeds' if r['exec_ok'] == '1' else 'model: fails'
        entry = {
            'grasps': len(sel),
            'outcomes': dict(collections.Counter(r['failure'] or 'success' for r in sel)),
            'collision_stop': dict(collections.Counter(
                f"{r['stop_part']}.{r['stop_face']} on {r['stop_body']}"
                for r in misses).most_common()),
            'collision_model_at_executed_pose': dict(collections.Counter(
                verdict(r) for r in misses)),
            'collision_stop_short_mm': sorted(round(float(r['stop_short']) * 1000)
                                              for r in misses),
        }
        if kind == 'parallel_jaw':
            entry['closed_empty_contacts'] = dict(collections.Counter(
                r['end_contacts'] or 'none' for r in empty).most_common())
            edges = (-1.0, -0.002, 0.0, 0.002, 0.004, 1.0)
            table = collections.defaultdict(collections.Counter)
            for r in sel:
                tip = float(r['tip_z']) + float(r['dz'])
                table[_bucket(tip, edges)][r['failure'] or 'success'] += 1
            entry['by_executed_tip_height'] = {k: dict(v) for k, v in sorted(table.items())}
        out[kind] = entry
    return out


def outcomes(path, first: int, last: int) -> dict:
    """Per gripper the outcomes of the observed grasps rated above 0 on heaps
    ``first .. last`` of a rows CSV or a calibration fit CSV (``source`` observed)."""
    with open(path, newline='') as f:
        rows = [r for r in csv.DictReader(f)
                if first <= int(r['heap_id']) <= last
                and r.get('source', 'observed') == 'observed'
                and float(r['predicted_quality']) > 0]
    out = {'csv': str(path), 'heaps': [first, last]}
    for kind in ('parallel_jaw', 'suction'):
        sel = [r for r in rows if r['gripper'] == kind]
        out[kind] = dict(grasps=len(sel), **dict(sorted(collections.Counter(
            r['failure'] or 'success' for r in sel).items())))
    return out


def wall_path_rejections(paths) -> dict:
    """Suction grasps of rows CSVs (rated above 0) that the approach-path check
    (``observed.probes_hit``) rejects on the bin walls alone, by outcome: the walls are
    known exactly, so this part of the check needs no heap's points."""
    from grasp_quality import observed
    from grasp_quality.evaluate import QualityParams
    from grasp_quality.heightmap import HeightMap
    params = QualityParams()
    hm = HeightMap([], None, (0.40, 0.30, 0.10), params.heightmap)
    cup, shaft = observed.cup_probes(params.suction, 2 * hm.pitch)
    rows = []
    for path in paths:
        with open(path, newline='') as f:
            rows += [r for r in csv.DictReader(f)
                     if r['gripper'] == 'suction' and float(r['predicted_quality']) > 0]
    pos = np.array([[float(r[f'p{a}']) for a in 'xyz'] for r in rows]).reshape(-1, 3)
    rot = np.array([[[float(r[f'r{i}{j}']) for j in range(3)] for i in range(3)]
                    for r in rows]).reshape(-1, 3, 3)
    skip = np.full(len(rows), -1)
    hit = (observed.probes_hit(hm, pos, rot, cup, skip)
           | observed.probes_hit(hm, pos, rot, shaft))
    return {'csv': [str(p) for p in paths], 'suction_grasps': len(rows),
            'rejected_by_outcome': dict(collections.Counter(
                r['failure'] or 'success' for r, h in zip(rows, hit) if h)),
            'wall_collisions': sum(r['failure'] == 'collision' and r['stop_body'] == 'wall'
                                   for r in rows)}


def _task(args):
    return heap_rows(*args)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--first', type=int)
    parser.add_argument('--heaps', type=int)
    parser.add_argument('--summary', type=pathlib.Path, nargs='+',
                        help='rows CSVs to summarise into --out (JSON) instead of a run')
    parser.add_argument('--compare', nargs='+', metavar='LABEL=CSV:FIRST:LAST',
                        help='outcome counts of CSVs on heap ranges into --out (JSON)')
    parser.add_argument('--seed', type=int, default=2026)
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--out', type=pathlib.Path, required=True)
    args = parser.parse_args(argv)
    if args.summary:
        out = summarise(args.summary)
        out['suction_wall_path'] = wall_path_rejections(args.summary)
        args.out.write_text(json.dumps(out, indent=1) + '\n')
        return 0
    if args.compare:
        out = {}
        for item in args.compare:
            label, spec = item.split('=', 1)
            path, first, last = spec.rsplit(':', 2)
            out[label] = outcomes(path, int(first), int(last))
        args.out.write_text(json.dumps(out, indent=1) + '\n')
        return 0
    if args.first is None or args.heaps is None:
        parser.error('expected --first and --heaps (or --summary)')
    if args.seed == 2026 and not (args.first + args.heaps <= 1800 or args.first >= 2700):
        parser.error('heaps 1800..2699 of seed 2026 are held out or reserved')
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tasks = [(i, args.seed) for i in range(args.first, args.first + args.heaps)]
    pool = multiprocessing.Pool(args.workers) if args.workers > 1 else None
    results = pool.imap(_task, tasks) if pool else map(_task, tasks)
    start, n = time.perf_counter(), 0
    try:
        with open(args.out, 'w', newline='') as f:
            writer = csv.DictWriter(f, COLUMNS, restval='')
            writer.writeheader()
            for res in results:
                writer.writerows(res['rows'])
                f.flush()
                n += len(res['rows'])
                print(f"heap {res['index']}: {len(res['rows'])} grasps, "
                      f"{res['seconds']:.1f} s ({n} in all, "
                      f'{time.perf_counter() - start:.0f} s)', file=sys.stderr)
    finally:
        if pool:
            pool.terminate()
    return 0


if __name__ == '__main__':
    sys.exit(main())
