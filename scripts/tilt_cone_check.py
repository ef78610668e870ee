"""What a wider suction approach cone would take: the objects of pile start states that
some executed candidate lifts with the cone at today's limit and wider (issues 24, 26).

Grasp quality samples suction approaches along the observed patch normal clipped into
the cup's cone (``SuctionGripper.max_approach_angle``, 10 deg, within the real driver's
``push_core.gripper.MAX_APPROACH_TILT_DEG``); an object leaning on others offers no face
within it.
This check rebuilds each round's start state (``clutter_removal``'s rounds of ``--seed``, the
``grasp_oracle_pile5`` states for 2426), observes it as the cycle does (``StudyIO``,
frame 0), and executes, per cluster and gripper, the ``--top`` best candidates the
points model ranks (``grasp_oracle.model_order``) within the limits, each from the
state restored exactly, with the cell's execution error. Jaws approach straight down
whatever the cone, so they run once; suction runs once per cone in ``--cones``, the
limit raised in this process only (the sim executes any approach; the real driver
refuses more than the limit).

    python scripts/tilt_cone_check.py --rounds 60 --seed 2426 --workers 2 \
        --out docs/results/tilt_cone/summary.json

Writes per round the objects taken by the jaws and by suction at each cone, and totals:
objects some candidate takes (jaws or suction) per cone, and the objects the wider cones
gain and lose against the first.
"""

import argparse
import json
import multiprocessing
import pathlib

import numpy as np


def round_taken(task: dict, cones: tuple, top: int) -> dict:
    """``{'round', 'objects', 'jaw': [...], 'suction': {cone: [...]}}`` of one round."""
    from dataclasses import replace
    from push_experiment import clutter_scenes, grasp_oracle as go
    from push_experiment.cell_cycle_study import QUALITY_SEED, StudyIO
    from push_experiment.config import StudyConfig
    from push_experiment.runner import _process_world
    cell = _process_world(StudyConfig()).cell
    rid = int(task['round_id'])
    scene = clutter_scenes.generate_round(cell, task['scene'], rid, task['seed'],
                                          task['kind'], task['n'])
    clutter_scenes.load_round(cell, scene)
    io = StudyIO(cell, scene.seed, cell.config.bin.size)
    io.frames = 0
    seen = io.current_scene()
    taken = {'parallel_jaw': set(), **{c: set() for c in cones}}
    for cone in cones:
        with go.suction_cone(replace(io.quality, include_zero_quality=True), cone) as params:
            cands = go.observed_candidates(go.observed_objects(seen), io.bin_size, params,
                                           np.random.default_rng(QUALITY_SEED))
        for g, c in enumerate(cands):
            if c.kind == 'parallel_jaw' and cone != cones[0]:
                continue
            key = 'parallel_jaw' if c.kind == 'parallel_jaw' else cone
            order = [int(i) for i in go.model_order(c) if c.within[i]][:top]
            for j, i in enumerate(order):
                out = go._execute(cell, scene, c.kind, c.positions[i], c.frames[i],
                                  c.widths[i], [int(task['seed']), int(cone), g, j])
                if getattr(out, 'success', False) and out.object_id is not None:
                    taken[key].add(int(out.object_id))
    return {'round': rid, 'objects': len(scene.objects),
            'jaw': sorted(taken['parallel_jaw']),
            'suction': {str(c): sorted(taken[c]) for c in cones}}


def _call(args):
    return round_taken(*args)


def totals(rows: list, cones: tuple) -> dict:
    """Objects some candidate takes per cone (jaws or suction), and gains and losses of
    each wider cone against the first."""
    first = str(cones[0])
    out = {'rounds': len(rows), 'objects': sum(r['objects'] for r in rows), 'cones': {}}
    for cone in map(str, cones):
        any_taken = [set(r['jaw']) | set(r['suction'][cone]) for r in rows]
        base = [set(r['jaw']) | set(r['suction'][first]) for r in rows]
        n = sum(len(s) for s in any_taken)
        out['cones'][cone] = {
            'taken': n, 'taken_rate': round(n / max(out['objects'], 1), 4),
            'by_suction': sum(len(r['suction'][cone]) for r in rows),
            'gained': sum(len(a - b) for a, b in zip(any_taken, base)),
            'lost': sum(len(b - a) for a, b in zip(any_taken, base))}
    out['by_jaw'] = sum(len(r['jaw']) for r in rows)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scene', default='pile_5')
    parser.add_argument('--rounds', type=int, default=60)
    parser.add_argument('--seed', type=int, default=2426)
    parser.add_argument('--cones', type=float, nargs='+', default=[10.0, 30.0],
                        help='suction approach cones, deg from vertical (first: the base)')
    parser.add_argument('--top', type=int, default=6)
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    from push_experiment.clutter_removal import round_tasks
    if args.rounds < 1 or args.top < 1 or args.workers < 1 or not args.cones or \
            any(not 0.0 < c <= 90.0 for c in args.cones):
        parser.error('expected --rounds, --top, --workers >= 1 and cones in (0, 90] deg')
    cones = tuple(float(c) for c in args.cones)
    tasks = round_tasks([args.scene], args.rounds, 0, args.seed, 5)
    jobs = [(t, cones, args.top) for t in tasks]
    if args.workers > 1:
        with multiprocessing.get_context('spawn').Pool(args.workers) as pool:
            rows = pool.map(_call, jobs, chunksize=1)
    else:
        rows = [_call(j) for j in jobs]
    from push_experiment.cli import source_version
    result = {'command': 'python scripts/tilt_cone_check.py --scene {} --rounds {} --seed {} '
                         '--cones {} --top {} --workers {} --out {}'.format(
                             args.scene, args.rounds, args.seed,
                             ' '.join(f'{c:g}' for c in cones), args.top, args.workers,
                             args.out),
              'source': source_version(), 'totals': totals(rows, cones), 'rounds': rows}
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + '\n')
    t = result['totals']
    for cone, c in t['cones'].items():
        print(f"cone {cone} deg: {c['taken']} of {t['objects']} objects taken by some "
              f"candidate ({c['taken_rate']:.3f}); suction {c['by_suction']}; "
              f"+{c['gained']} / -{c['lost']} against {cones[0]:g} deg")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
