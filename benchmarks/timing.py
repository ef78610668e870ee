"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/<script>``)."""

import statistics
import time


def median_ms(call, repeats: int) -> float:
    """Median wall time of ``call()`` over ``repeats`` runs, ms, after one warm-up call."""
    call()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)
