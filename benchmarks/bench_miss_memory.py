"""Benchmark: what the cycle's memory of missed objects adds to one step.

``push_cell.step.cycle_step`` follows every missed object from scene to scene
(``MissedGrasps.earlier``: each remembered place matched to its nearest object) and
rates its grasps by the retry map before deciding. This times one step in one process
on an in-memory CycleIO (no services: the evaluation's answer is given, so only the
step's own work is measured) with ``--objects`` objects, each with a jaw and a suction
grasp, and ``--missed`` of them remembered: with the memory (the fitted map of
``docs/results/retry_memory/fit/calibration.json``) against the baseline, the same step
without it (``misses=None``), in the same run. Every grasp misses and the scene moves
each step, so the memory works on every step.

Usage: ``python benchmarks/bench_miss_memory.py [--objects 10] [--missed 3]
[--repeats 2000]``. The last line printed is one JSON object.
"""

import argparse
import json

import numpy as np
from push_cell.cycle import CycleCounters
from push_cell.params import CycleParams
from push_cell.step import cycle_step, Evaluation, MissedGrasps
from timing import median_ms

#: docs/results/retry_memory/fit/calibration.json's map (not the cycle's default).
FITTED = CycleParams(retry_calibration_predicted=(0.113462, 0.555505, 0.748003, 0.897026),
                     retry_calibration_picked=(0.0, 0.529412, 0.576923, 0.732394),
                     max_consecutive_failures=10 ** 9)


class Grasp:
    def __init__(self, object_id, quality):
        self.object_id, self.quality = object_id, quality


class Cell:
    """A CycleIO whose scene is ``n`` centroids on a row; every grasp misses."""

    def __init__(self, n: int):
        self.grasps = [Grasp(i, 0.95 - 0.01 * i) for i in range(n) for _ in range(2)]
        self.scene = [(0.06 * i, 0.0, 0.02) for i in range(n)]

    def evaluate(self, scene, include_zero_quality=False):
        return Evaluation(max(g.quality for g in self.grasps), self.grasps,
                          [g.quality for g in self.grasps])

    def grasp(self, grasp):
        return False, 'slipped'

    def centroids(self, scene):
        return [list(c) for c in scene]

    def object_centroids(self, scene):
        return list(enumerate(scene))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--objects', type=int, default=10)
    p.add_argument('--missed', type=int, default=3)
    p.add_argument('--repeats', type=int, default=2000)
    args = p.parse_args(argv)
    cell = Cell(args.objects)
    # Two scenes a few mm apart, alternated: never the unchanged scene, always followed.
    scenes = [cell.scene, [(x + 0.006, y, z) for x, y, z in cell.scene]]
    counters, state = CycleCounters(), {'k': 0}

    def remembered():
        misses = MissedGrasps()
        misses.places = [np.array(c) for c in cell.scene[:args.missed]]
        return misses

    misses = remembered()

    def with_memory():
        nonlocal misses
        if len(misses.places) != args.missed:
            misses = remembered()
        state['k'] += 1
        cycle_step(cell, scenes[state['k'] % 2], FITTED, counters, misses)

    def without():
        state['k'] += 1
        cycle_step(cell, scenes[state['k'] % 2], FITTED, counters)

    base = median_ms(without, args.repeats)
    memory = median_ms(with_memory, args.repeats)
    print(f'one step, {args.objects} objects, {2 * args.objects} grasps: without memory '
          f'{1e3 * base:.1f} us, with {args.missed} remembered {1e3 * memory:.1f} us '
          f'({memory / base:.2f}x)')
    print(json.dumps({'objects': args.objects, 'missed': args.missed,
                      'without_us': round(1e3 * base, 2), 'with_us': round(1e3 * memory, 2),
                      'ratio': round(memory / base, 3)}))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
