"""Throughput of push_experiment: heaps per minute per worker and the paper-sized projection.

A fixed small study (seed 0, the five policies, ground-truth input, default settings)
runs once with one worker and once with two (spawn pool). Prints per-stage figures and,
as its last line, a JSON object with ``heaps_per_minute`` (one worker),
``heaps_per_minute_2_workers`` and ``projected_minutes_1000`` (1,000 heaps x 5
policies with two workers on this machine, from the two-worker rate).

    python benchmarks/bench_experiment.py [--heaps N]
"""

import argparse
import json
import os
import tempfile
import time

from push_experiment import runner
from push_experiment.config import StudyConfig


def timed_study(n_heaps: int, workers: int, first: int) -> tuple[float, list]:
    """Wall seconds and results of heaps ``first..first+n-1`` with ``workers``."""
    tasks = runner.heap_tasks(n_heaps, 0, first=first)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        results = runner.run_tasks(tasks, StudyConfig(), out, workers=workers,
                                   progress=False)
        return time.perf_counter() - start, results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--heaps', type=int, default=4, help='heaps per worker')
    args = parser.parse_args()
    cpus = len(os.sched_getaffinity(0))
    t1, res1 = timed_study(args.heaps, 1, 0)
    t2, res2 = timed_study(2 * args.heaps, 2, 1000)
    per_heap = [r['elapsed_s'] for r in res1 + res2]
    ok = sum(r['ok'] for r in res1 + res2)
    hpm1 = 60.0 * len(res1) / t1
    hpm2 = 60.0 * len(res2) / t2
    projected = 1000.0 / hpm2
    print(f'1 worker : {len(res1)} heaps in {t1:.1f} s -> {hpm1:.2f} heaps/min')
    print(f'2 workers: {len(res2)} heaps in {t2:.1f} s -> {hpm2:.2f} heaps/min '
          f'({hpm2 / 2:.2f} per worker; {cpus} CPUs)')
    print(f'per heap (Algorithm 1 + 5 rollouts): median '
          f'{sorted(per_heap)[len(per_heap) // 2]:.2f} s, max {max(per_heap):.2f} s; '
          f'{ok} of {len(per_heap)} heaps gave a scenario')
    print(f'projected paper-sized study (1,000 heaps x 5 policies, 2 workers): '
          f'{projected:.0f} min')
    print(json.dumps({'heaps_per_minute': round(hpm1, 3),
                      'heaps_per_minute_2_workers': round(hpm2, 3),
                      'heaps_per_minute_per_worker_2_workers': round(hpm2 / 2, 3),
                      'median_heap_s': round(sorted(per_heap)[len(per_heap) // 2], 3),
                      'projected_minutes_1000': round(projected, 1),
                      'heaps_1_worker': len(res1), 'heaps_2_workers': len(res2),
                      'cpus': cpus}))


if __name__ == '__main__':
    main()
