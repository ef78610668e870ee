"""Benchmark of driver_node's real-mode core: preparing a push and checking arrival.

- ``prepare_ms``: :meth:`RealExecutor.prepare` (fresh joint states -> plan -> 14-joint
  controller trajectory -> limit checks), against ``plan_ms``, :func:`plan_push` alone
  in the same process (the ratio is the cost of the controller trajectory and its
  checks on top of planning).
- ``step_us``: one :meth:`TrajectoryTracker.step` (what the monitor timer does at
  ``monitor_rate``), as a fraction of the default 20 ms monitor period.

The last line is one JSON object.

    python benchmarks/bench_driver.py [--repeats N]
"""

import argparse
import json
import statistics
import tempfile
import time

import numpy as np
import pybullet
from yumi_driver_sim.driver_params import RealParams
from yumi_driver_sim.real_executor import RealExecutor
from yumi_driver_sim.tracking import JointStateBuffer
from yumi_motion.cell_layout import CellLayout
from yumi_motion.push_motion import plan_push
from yumi_motion.yumi import CHAIN_ORDER, joint_name, YumiKinematics

PUSHES = [((-0.06, 0.02, 0.015), (0.06, 0.02, 0.015)),
          ((0.05, -0.05, 0.015), (0.12, -0.05, 0.015)),
          ((-0.10, -0.06, 0.02), (-0.02, 0.04, 0.02))]


def home_states(now: float) -> JointStateBuffer:
    states = JointStateBuffer()
    for arm in ('left', 'right'):
        states.update([joint_name(arm, n) for n in CHAIN_ORDER], YumiKinematics.home(arm),
                      now)
    return states


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args()
    layout = CellLayout()
    client = pybullet.connect(pybullet.DIRECT)
    try:
        kin = YumiKinematics(client, (0, 0, 0, 0, 0, 0, 1), tempfile.mkdtemp(),
                             world_T_bin=layout.base_T_bin())
        executor = RealExecutor(kin, layout, RealParams(dry_run=False))
        plan_ms, prepare_ms, step_us = [], [], []
        for _ in range(args.repeats):
            for start, end in PUSHES:
                t0 = time.perf_counter()
                plan_push(kin, layout, start, end, q_start={
                    arm: YumiKinematics.home(arm) for arm in ('left', 'right')})
                plan_ms.append(1e3 * (time.perf_counter() - t0))
                t0 = time.perf_counter()
                prepared = executor.prepare(start, end, home_states(0.0), now=0.0)
                prepare_ms.append(1e3 * (time.perf_counter() - t0))
                traj = prepared.trajectory
                tracker = executor.tracker(prepared, t_sent=0.0)
                grid = np.linspace(0.0, traj.duration, 200)
                ages = np.zeros(len(traj.joint_names))
                states = [traj.desired(t) for t in grid]
                t0 = time.perf_counter()
                for t, q in zip(grid, states):
                    tracker.step(t, q, ages, np.full(len(ages), t))
                step_us.append(1e6 * (time.perf_counter() - t0) / len(grid))
    finally:
        pybullet.disconnect(client)
    out = {'plan_ms': round(statistics.median(plan_ms), 1),
           'prepare_ms': round(statistics.median(prepare_ms), 1),
           'prepare_over_plan': round(statistics.median(prepare_ms)
                                      / statistics.median(plan_ms), 3),
           'step_us': round(statistics.median(step_us), 1),
           'step_fraction_of_20ms_period': round(statistics.median(step_us) / 20000.0, 5)}
    for key, value in out.items():
        print(f'{key}: {value}')
    print(json.dumps(out))


if __name__ == '__main__':
    main()
