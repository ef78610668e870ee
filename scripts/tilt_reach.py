"""How much of the bin the YuMi reaches with a tilted tool: grasps planned by the driver.

::

    python scripts/tilt_reach.py --out docs/results/tilt_cone/reach.json

Draws ``--grasps`` suction grasps (seeded): a point uniform in the workspace's footprint
less ``--margin`` from the walls, 20 to 60 mm above the floor, the approach tilted by each
of ``--tilts`` degrees towards a uniform direction; plans each with
``yumi_motion.grasp_motion.plan_grasp`` (IK of the tilted tool, both arms, the default
place pose: what the real driver runs before it moves) with the tilt limit lifted to the
largest tilt in this process, and counts per tilt the grasps planned and the refusals by
kind (``workspace``: the pre-grasp point leaves the bin; ``place``: the grasp is reached
but not the place; ``ik``: no arm reaches the grasp).
"""

import argparse
import collections
import json
import math
import os
import tempfile

import numpy as np
from push_experiment.cli import source_version
import pybullet
from scipy.spatial.transform import Rotation
from yumi_motion import grasp_motion
from yumi_motion.cell_layout import CellLayout
from yumi_motion.yumi import YumiKinematics

DOWN = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def refusal_kind(message: str) -> str:
    if 'outside the workspace' in message:
        return 'workspace'
    return 'place' if 'place' in message else 'ik'


def reach(tilts, grasps: int, seed: int, margin: float) -> dict:
    layout = CellLayout()
    client = pybullet.connect(pybullet.DIRECT)
    kin = YumiKinematics(client, (0, 0, 0, 0, 0, 0, 1),
                         os.path.join(tempfile.gettempdir(), 'tilt_reach_urdf'),
                         world_T_bin=layout.base_T_bin())
    rng = np.random.default_rng(seed)
    lo = np.asarray(layout.workspace_min) + margin
    hi = np.asarray(layout.workspace_max) - margin
    points = np.column_stack([rng.uniform(lo[0], hi[0], grasps),
                              rng.uniform(lo[1], hi[1], grasps),
                              rng.uniform(0.02, 0.06, grasps)])
    towards = rng.uniform(0.0, 2.0 * math.pi, grasps)
    limit = grasp_motion.MAX_TILT_DEG
    grasp_motion.MAX_TILT_DEG = max(tilts)
    out = {}
    try:
        for tilt in tilts:
            counts = collections.Counter()
            for point, angle in zip(points, towards):
                axis = np.array([math.cos(angle), math.sin(angle), 0.0])
                rot = Rotation.from_rotvec(math.radians(tilt) * axis).as_matrix() @ DOWN
                try:
                    grasp_motion.plan_grasp(kin, layout, 'suction', point, rot, 0.0,
                                            place_pose=grasp_motion.DEFAULT_PLACE_POSE)
                    counts['planned'] += 1
                except grasp_motion.GraspRefused as exc:
                    counts[refusal_kind(str(exc))] += 1
            out[f'{tilt:g}'] = {k: counts[k] for k in ('planned', 'workspace', 'place', 'ik')}
            out[f'{tilt:g}']['planned_rate'] = round(counts['planned'] / grasps, 4)
            print(f'tilt {tilt:g} deg: {dict(out[f"{tilt:g}"])}', flush=True)
    finally:
        grasp_motion.MAX_TILT_DEG = limit
        pybullet.disconnect(client)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--tilts', type=float, nargs='+', default=[0.0, 10.0, 20.0, 30.0])
    parser.add_argument('--grasps', type=int, default=200)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--margin', type=float, default=0.02,
                        help='points at least this far from the walls, m')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    result = {'command': 'python scripts/tilt_reach.py ' + ' '.join(
        [f'--tilts {" ".join(f"{t:g}" for t in args.tilts)}', f'--grasps {args.grasps}',
         f'--seed {args.seed}', f'--margin {args.margin:g}', f'--out {args.out}']),
        'source': source_version(), 'grasps': args.grasps,
        'tilts': reach(args.tilts, args.grasps, args.seed, args.margin)}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, 'w') as f:
        json.dump(result, f, indent=1)
        f.write('\n')


if __name__ == '__main__':
    main()
