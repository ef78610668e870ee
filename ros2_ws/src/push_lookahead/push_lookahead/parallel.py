"""sim_lookahead's candidates simulated in parallel: the same scores, sooner.

Each prediction is independent of the others: :meth:`PushForwardModel.predict` runs in a
world rebuilt from the loaded scene, and every grasp evaluation uses the same seed. So
the (candidate, friction) jobs can be split between processes, each with its own
forward model loaded with the same scene, and give the scores one process would give,
bit for bit (``test/test_parallel.py``). The shares are balanced by each job's
estimated physics steps (:func:`balance`). The planner's process runs the first share
itself; ``workers - 1`` helper processes (started once, with ``spawn``: a ROS process
has threads, and ``fork`` would copy their locks) run the rest.

Plain Python, no rclpy; the pool is this process's (:func:`shutdown` ends it).
"""

from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import multiprocessing
import os
import signal
import threading
import time

import numpy as np

_POOL = None
_POOL_SIZE = 0
#: planner_node warms the pool up in a thread while a plan may already be asking for it.
_LOCK = threading.RLock()


def _pool(helpers: int) -> ProcessPoolExecutor:
    """This process's pool of ``helpers`` processes (made, or remade at another size)."""
    global _POOL, _POOL_SIZE
    with _LOCK:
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
    with _LOCK:
        if _POOL is not None:
            _POOL.shutdown(wait=True, cancel_futures=True)
        _POOL, _POOL_SIZE = None, 0


def _warm() -> None:
    """A helper's start: ignore Ctrl-C (it reaches the terminal's whole process group;
    the planner's process ends its helpers), end itself if that process dies without
    ending it (killed: the pool's queue would wait forever, its pipe's both ends are the
    helper's too), import what it will run, make its forward model."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    threading.Thread(target=_exit_with, args=(parent,), name='parent_watch',
                     daemon=True).start()
    from push_lookahead import policies
    policies.shared_forward_model()


def _exit_with(parent: int, period: float = 1.0) -> None:
    """End this process within ``period`` s of process ``parent`` ending."""
    while os.getppid() == parent:
        time.sleep(period)
    os._exit(0)


def warm_up(workers: int) -> int:
    """Start the helpers of ``workers`` now (the first plan need not wait for them);
    returns how many run."""
    if workers <= 1:
        return 0
    pool = _pool(workers - 1)
    for future in [pool.submit(_noop) for _ in range(workers - 1)]:
        future.result()
    return workers - 1


def _noop() -> None:
    return None


def job_costs(jobs: list, params=None) -> list:
    """Estimated cost of each (start, end, friction) job, in physics steps.

    The push's steps (travel over ``push_speed * time_step``), the settle steps, and
    QUALITY_STEPS for the world's rebuild and the grasp evaluation, which cost about the
    same for every job (``benchmarks/bench_lookahead.py`` times both).
    """
    from push_lookahead.forward_model import ModelParams
    p = params or ModelParams()
    settle = int(round(p.settle_time / p.time_step))
    return [max(1, int(np.ceil(np.linalg.norm(np.asarray(end, float)[:2]
                                              - np.asarray(start, float)[:2])
                               / (p.push_speed * p.time_step)))) + settle + QUALITY_STEPS
            for start, end, _ in jobs]


#: A job's rebuild and grasp evaluation, in physics steps (about 30 ms against 0.1 to 0.2
#: ms per step on the project's 2-core machine).
QUALITY_STEPS = 200


def balance(costs: list, parts: int) -> list:
    """``parts`` lists of job indices (each ascending) with near-equal total ``costs``.

    Longest job first to the least loaded part (ties: the lower index), so a part does
    not wait for another's long pushes as contiguous halves did (one heap's halves: 0.89
    against 1.60 s of predictions). Deterministic; which process runs a job does not
    change its result (module docstring).
    """
    loads = [0.0] * parts
    shares = [[] for _ in range(parts)]
    for index in sorted(range(len(costs)), key=lambda i: (-costs[i], i)):
        part = min(range(parts), key=lambda k: (loads[k], k))
        loads[part] += costs[index]
        shares[part].append(index)
    return [sorted(share) for share in shares]


def parallel_scores(scene, pusher, jobs: list, workers: int, deadline: float | None = None
                    ) -> list:
    """``policies.predicted_qualities`` of ``jobs`` over ``workers`` processes (this one
    included), each stopping at ``deadline`` (``time.monotonic()``, one clock for every
    process of the machine; NaN for the jobs not started by then).

    ``workers`` <= 1 or a single job: this process alone. A helper pool that broke (a
    helper died) is remade once; a second failure raises.
    """
    from push_lookahead.policies import predicted_qualities
    parts = min(int(workers), len(jobs))
    if parts <= 1:
        return predicted_qualities(scene, pusher, jobs, deadline=deadline)
    shares = balance(job_costs(jobs), parts)
    for attempt in (0, 1):
        try:
            pool = _pool(parts - 1)
            futures = [pool.submit(predicted_qualities, scene, pusher, [jobs[i] for i in share],
                                   None, deadline)
                       for share in shares[1:]]
            first = predicted_qualities(scene, pusher, [jobs[i] for i in shares[0]],
                                        deadline=deadline)
            rest = [f.result() for f in futures]
        except BrokenProcessPool:
            shutdown()
            if attempt:
                raise
            continue
        out = [0.0] * len(jobs)
        for share, qualities in zip(shares, [first] + rest):
            for i, q in zip(share, qualities):
                out[i] = q
        return out
    raise RuntimeError('unreachable')
