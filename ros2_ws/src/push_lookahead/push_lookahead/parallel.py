"""sim_lookahead's candidates simulated in parallel: the same scores, sooner.

Each prediction is independent of the others: :meth:`PushForwardModel.predict` runs in a
world rebuilt from the loaded scene, and every grasp evaluation uses the same seed. So
the (candidate, friction) jobs can be split between processes, each with its own
forward model loaded with the same scene, and give the scores one process would give,
bit for bit (``test/test_parallel.py``). The planner's process runs the first share
itself; ``workers - 1`` helper processes (started once, with ``spawn``: a ROS process
has threads, and ``fork`` would copy their locks) run the rest.

Plain Python, no rclpy; the pool is this process's (:func:`shutdown` ends it).
"""

from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import multiprocessing

import numpy as np

_POOL = None
_POOL_SIZE = 0


def _pool(helpers: int) -> ProcessPoolExecutor:
    """This process's pool of ``helpers`` processes (made, or remade at another size)."""
    global _POOL, _POOL_SIZE
    if _POOL is None or _POOL_SIZE != helpers:
        shutdown()
        _POOL = ProcessPoolExecutor(max_workers=helpers,
                                    mp_context=multiprocessing.get_context('spawn'),
                                    initializer=_warm)
        _POOL_SIZE = helpers
    return _POOL


def shutdown() -> None:
    """End this process's helper processes (idempotent)."""
    global _POOL, _POOL_SIZE
    if _POOL is not None:
        _POOL.shutdown(wait=True, cancel_futures=True)
    _POOL, _POOL_SIZE = None, 0


def _warm() -> None:
    """A helper's start: import what it will run and make its forward model."""
    from push_lookahead import policies
    policies.shared_forward_model()


def warm_up(workers: int) -> None:
    """Start the helpers of ``workers`` now (the first plan need not wait for them)."""
    if workers > 1:
        pool = _pool(workers - 1)
        for future in [pool.submit(_noop) for _ in range(workers - 1)]:
            future.result()


def _noop() -> None:
    return None


def split(n_jobs: int, parts: int) -> list:
    """``parts`` contiguous (start, stop) ranges covering ``range(n_jobs)``, sizes within 1."""
    bounds = np.linspace(0, n_jobs, parts + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


def parallel_scores(scene, pusher, jobs: list, workers: int) -> list:
    """``policies.predicted_qualities`` of ``jobs`` over ``workers`` processes (this one
    included).

    ``workers`` <= 1 or a single job: this process alone. A helper pool that broke (a
    helper died) is remade once; a second failure raises.
    """
    from push_lookahead.policies import predicted_qualities
    parts = min(int(workers), len(jobs))
    if parts <= 1:
        return predicted_qualities(scene, pusher, jobs)
    ranges = split(len(jobs), parts)
    for attempt in (0, 1):
        try:
            pool = _pool(parts - 1)
            futures = [pool.submit(predicted_qualities, scene, pusher, jobs[a:b])
                       for a, b in ranges[1:]]
            first = predicted_qualities(scene, pusher, jobs[ranges[0][0]:ranges[0][1]])
            rest = [f.result() for f in futures]
        except BrokenProcessPool:
            shutdown()
            if attempt:
                raise
            continue
        return first + [q for chunk in rest for q in chunk]
    raise RuntimeError('unreachable')
