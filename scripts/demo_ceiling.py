"""How many of `make demo`'s objects could any observed grasp pick from the first view
(issue 24's demo target: at least 12 of its 19)?

Each heap of ``scripts/demo_heaps`` is loaded on a simulated cell and observed as the
grasp calibration observes (``grasp_calibration.observed_objects``: the sim PhoXi's
default view, 3 fused scans, segmented); every candidate the points model samples for
every cluster and gripper (``grasp_oracle.observed_candidates``, grasp_quality_node's
defaults, ``include_zero_quality``) that is within the tilt limit and stroke is then
executed from the heap restored exactly, with the cell's execution error
(``config.CELL_GRASP_ERROR``) seeded per candidate and no target object (whatever rises
with the gripper counts). An object "some candidate picks" if at least one execution
lifted it. Only the first view: pushes and picks change what later views offer.

    python scripts/demo_ceiling.py --out docs/results/demo_ceiling/summary.json
    python scripts/demo_ceiling.py --suction-cone 30 \
        --out docs/results/tilt_cone/demo_ceiling_30.json

``--suction-cone DEG``: the suction approach cone set to DEG (the driver's limit raised to
it if below) in this process only (the sim executes any approach; the real path refuses more; see
``docs/results/tilt_cone``).

Writes, per heap, the objects some candidate picks and, per cluster and gripper, the
candidates executed, their successes, the best predicted quality and whether the
model's best candidate (``grasp_oracle.model_order``) succeeded.
"""

import argparse
from dataclasses import replace
import json
import pathlib

import numpy as np

HEAPS = pathlib.Path(__file__).resolve().parent / 'demo_heaps'
#: Camera frame seed of the observation (grasp_calibration's [key, frame] form).
FRAME_SEED = (7, 0)


def heap_ceiling(path: pathlib.Path, heap_no: int, cone: float | None = None) -> dict:
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from push_experiment import grasp_calibration as gc
    from push_experiment.config import CELL_GRASP_ERROR
    from push_experiment.grasp_oracle import model_order, observed_candidates, suction_cone
    from push_sim.grasp_execution import execute_grasp, GraspExecParams
    from push_sim.heap import HeapState
    data = json.loads(path.read_text())
    state = HeapState.from_dict(data['state'])
    _, cell = gc._world()
    cell.restore(state)
    base = replace(gc.observed_params(cell, GraspQualityNodeParams().quality_params()),
                   include_zero_quality=True)
    with suction_cone(base, cone) as params:
        objects, _ = gc.observed_objects(cell, list(FRAME_SEED), params)
        cands = observed_candidates(objects, tuple(cell.config.bin.size), params,
                                    np.random.default_rng(0))
    exec_params = GraspExecParams(position_noise=CELL_GRASP_ERROR[0],
                                  rotation_noise=CELL_GRASP_ERROR[1])
    clusters, picked = [], set()
    for g, c in enumerate(cands):
        order = [int(i) for i in model_order(c) if c.within[i]]
        wins = []
        for i in order:
            cell.restore(state)
            out = execute_grasp(cell, c.kind, c.positions[i], c.frames[i], float(c.widths[i]),
                                None, params=exec_params, settle=False,
                                rng=np.random.default_rng([heap_no, g, i]))
            wins.append(bool(out.success))
            if out.success and out.object_id is not None:
                picked.add(int(out.object_id))
        clusters.append({'cluster': c.object_id, 'gripper': c.kind, 'executed': len(order),
                         'successes': int(sum(wins)),
                         'best_predicted': round(float(c.predicted[order[0]]), 6)
                         if order else None,
                         'best_succeeded': bool(wins[0]) if order else None})
    return {'heap': path.name, 'objects': len(state.objects), 'clusters': len(objects),
            'picked_by_some_candidate': sorted(picked), 'grippers': clusters}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True)
    parser.add_argument('--suction-cone', type=float, default=None,
                        help='suction approach cone, deg from vertical (default: the '
                             "driver's limit)")
    args = parser.parse_args(argv)
    cone = args.suction_cone
    if cone is not None and not 0.0 < cone <= 90.0:
        parser.error(f'expected --suction-cone in (0, 90] deg, got {cone}')
    heaps = [heap_ceiling(p, k, cone) for k, p in enumerate(sorted(HEAPS.glob('heap_*.json')))]
    result = {'frame_seed': list(FRAME_SEED), 'suction_cone_deg': cone, 'heaps': heaps,
              'objects': sum(h['objects'] for h in heaps),
              'picked_by_some_candidate': sum(len(h['picked_by_some_candidate'])
                                              for h in heaps)}
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + '\n')
    print(f"{result['picked_by_some_candidate']} of {result['objects']} objects picked by "
          f'some candidate from the first view')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
