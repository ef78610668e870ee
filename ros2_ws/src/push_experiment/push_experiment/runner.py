"""Task model and execution of the study: serial, local processes, or Ray.

One task is one heap: ``HeapTask(index, heap_id, seed)``. Heap i's seed is the first
word of ``SeedSequence(master_seed, spawn_key=(i,))`` (what ``SeedSequence(s).spawn``
gives as child i), so a heap depends only on the master seed and its index, never on
the number of heaps, workers or the backend. :func:`run_task` is a pure function of
(task, config): it generates the heap (Algorithm 1) and runs every policy on it in
the calling process's own pybullet DIRECT client, and returns plain dicts, so the
same function runs serially, in a ``multiprocessing`` pool (spawn context: every
worker imports the package afresh and opens its own client) or as a Ray remote task.

Results are written one file per heap under ``DIR/heaps/`` as they arrive (atomic
rename), so ``resume=True`` skips heaps whose file exists and was made with the same
config; the final table is sorted by (heap_id, policy) whatever the arrival order.
"""

from dataclasses import dataclass
import json
import multiprocessing
import os
import sys
import time
import traceback
from typing import Callable, Iterable

import numpy as np

from push_experiment.config import StudyConfig

HEAPS_DIR = 'heaps'


@dataclass(frozen=True)
class HeapTask:
    """One heap of the study.

    Attributes
    ----------
    index : int
        Position in the study, 0-based (also the heap id).
    heap_id : int
    seed : int
        Seed of the heap (uint32), derived from the master seed and the index.
    """

    index: int
    heap_id: int
    seed: int

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {'index': self.index, 'heap_id': self.heap_id, 'seed': self.seed}


def heap_seed(master_seed: int, index: int) -> int:
    """Seed of heap ``index``: first uint32 word of SeedSequence(master, spawn_key=(i,))."""
    if int(master_seed) < 0 or int(index) < 0:
        raise ValueError(f'expected non-negative seed and index, got {master_seed}, {index}')
    ss = np.random.SeedSequence(int(master_seed), spawn_key=(int(index),))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def heap_tasks(n_heaps: int, master_seed: int, first: int = 0) -> list[HeapTask]:
    """Tasks for heaps ``first .. first + n_heaps - 1`` of the study with ``master_seed``.

    Raises
    ------
    ValueError
        On a negative count, seed or first index.
    """
    if isinstance(n_heaps, bool) or int(n_heaps) != n_heaps or n_heaps < 0:
        raise ValueError(f'expected a non-negative integer number of heaps, got {n_heaps!r}')
    if int(first) < 0:
        raise ValueError(f'expected first >= 0, got {first}')
    return [HeapTask(i, i, heap_seed(master_seed, i))
            for i in range(int(first), int(first) + int(n_heaps))]


_WORLD = None


def _process_world(config: StudyConfig):
    """This process's simulation world (one pybullet DIRECT cell per process)."""
    global _WORLD
    if _WORLD is None or _WORLD.key != config.sim_key():
        from push_experiment.rollout import StudyWorld
        if _WORLD is not None:
            _WORLD.close()
        _WORLD = StudyWorld(config)
    return _WORLD


def run_task(task: dict, config: dict, stored: dict | None = None) -> dict:
    """Generate heap ``task`` and run every policy on it; pure function of its inputs.

    Parameters
    ----------
    task : dict
        ``HeapTask.to_dict()``.
    config : dict
        ``StudyConfig.to_dict()``.
    stored : dict, optional
        The heap's line of a heaps file (``states``): its saved scenario replaces
        Algorithm 1 (``rollout.run_heap``).

    Returns
    -------
    dict
        ``task``, ``ok``, ``reason``, ``rows`` (one dict per policy), ``scenario`` (the
        saved heap state, JSON-ready), ``attempts`` and ``elapsed_s``. An exception in
        the heap gives ``ok`` false with the error in ``reason`` and ``traceback``.
    """
    from push_experiment.rollout import run_heap
    start = time.perf_counter()
    study = StudyConfig.from_dict(config)
    try:
        result = run_heap(HeapTask(**task), study, _process_world(study), stored)
    except Exception as err:  # noqa: B902 - one bad heap must not end a long study
        # Reported (stats count it, the CLI lists it) rather than raised; the world is
        # rebuilt so the next heap starts clean.
        global _WORLD
        if _WORLD is not None:
            _WORLD.close()
            _WORLD = None
        result = {'ok': False, 'reason': f'error: {type(err).__name__}: {err}',
                  'traceback': traceback.format_exc(), 'rows': [], 'scenario': None,
                  'attempts': []}
    result['task'] = dict(task)
    result['elapsed_s'] = time.perf_counter() - start
    return result


class Progress:
    """A plain-text progress bar with rate and ETA on a stream (stderr by default)."""

    def __init__(self, total: int, done: int = 0, stream=None, width: int = 30,
                 label: str = 'heaps') -> None:
        self.total, self.done, self.width, self.label = int(total), int(done), width, label
        self.stream = sys.stderr if stream is None else stream
        self.start_done = self.done
        self.start = time.perf_counter()
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def text(self) -> str:
        """The current bar, e.g. ``[#####     ] 5/10 heaps 2.0/min ETA 0:02:30``."""
        frac = self.done / self.total if self.total else 1.0
        bar = '#' * int(round(frac * self.width))
        elapsed = time.perf_counter() - self.start
        new = self.done - self.start_done
        rate = new / elapsed * 60.0 if elapsed > 0 and new else 0.0
        if new:
            eta = f'ETA {_hms(elapsed / new * (self.total - self.done))}'
        else:
            eta = 'ETA --:--:--'
        return (f'[{bar:<{self.width}}] {self.done}/{self.total} {self.label} '
                f'{rate:.1f}/min elapsed {_hms(elapsed)} {eta}')

    def update(self, n: int = 1) -> None:
        """Advance by ``n`` and redraw (a new line per update when not a terminal)."""
        self.done += n
        self.draw()

    def draw(self) -> None:
        """Write the bar."""
        end = '' if self.tty and self.done < self.total else '\n'
        self.stream.write(('\r' if self.tty else '') + self.text() + end)
        self.stream.flush()


def _hms(seconds: float) -> str:
    s = int(round(max(seconds, 0.0)))
    return f'{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}'


def heap_path(out_dir: str, heap_id: int) -> str:
    """Path of the per-heap result file."""
    return os.path.join(out_dir, HEAPS_DIR, f'heap_{int(heap_id):06d}.json')


def write_heap_result(out_dir: str, result: dict, digest: str) -> str:
    """Write one heap's result atomically; return its path."""
    path = heap_path(out_dir, result['task']['heap_id'])
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f'{path}.{os.getpid()}.tmp'
    with open(tmp, 'w') as f:
        json.dump({'config_digest': digest, **result}, f, allow_nan=True)
    os.replace(tmp, path)
    return path


def read_heap_result(out_dir: str, task: HeapTask, digest: str) -> dict | None:
    """The stored result of ``task``, None if absent or unreadable.

    Raises
    ------
    ValueError
        If the file was made with a different config or for a different seed.
    """
    path = heap_path(out_dir, task.heap_id)
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError):
        return None
    if data.get('config_digest') != digest or data['task']['seed'] != task.seed:
        raise ValueError(f'expected {path} to come from the same study (config {digest}, '
                         f'seed {task.seed}), got config {data.get("config_digest")} and '
                         f'seed {data["task"]["seed"]}; use a new --out or drop --resume')
    data.pop('config_digest')
    return data


def run_tasks(tasks: list[HeapTask], config: StudyConfig, out_dir: str, workers: int = 1,
              ray_address: str | None = None, resume: bool = False,
              progress: bool = True, saved: dict | None = None) -> list[dict]:
    """Run (or, with ``resume``, reuse) every task; results sorted by heap id.

    Parameters
    ----------
    tasks : list of HeapTask
    config : StudyConfig
    out_dir : str
        Results go to ``out_dir/heaps/heap_NNNNNN.json`` as each heap finishes.
    workers : int
        Local processes (1 = this process); with ``ray_address``, the CPUs of a local
        Ray instance started for address 'local'.
    ray_address : str or None
        Run the tasks as Ray remote tasks on this cluster ('local' starts one here,
        'auto' joins the running cluster, else 'host:port' or 'ray://host:port').
    resume : bool
        Skip heaps whose result file exists (and was made with the same config).
    progress : bool
        Progress bar on stderr.
    saved : dict, optional
        {heap_id: heaps-file line}: run the rollouts on these saved heaps instead of
        Algorithm 1 (:func:`run_task`).

    Raises
    ------
    ValueError
        ``workers < 1``, or ``resume`` over files of a different study.
    RuntimeError
        ``ray_address`` given but Ray is not installed.
    """
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f'expected workers >= 1, got {workers!r}')
    digest = config.digest()
    done, todo = {}, []
    for task in tasks:
        stored = read_heap_result(out_dir, task, digest) if resume else None
        if stored is not None:
            done[task.heap_id] = stored
        else:
            todo.append(task)
    bar = Progress(len(tasks), len(done)) if progress else None
    if bar is not None:
        bar.draw()

    def collect(result: dict) -> None:
        write_heap_result(out_dir, result, digest)
        done[result['task']['heap_id']] = result
        if bar is not None:
            bar.update()

    cfg = config.to_dict()
    jobs = [(t.to_dict(), cfg, None if saved is None else saved[t.heap_id]) for t in todo]
    if ray_address:
        _run_ray(jobs, ray_address, int(workers), collect)
    elif workers == 1 or len(todo) <= 1:
        for job in jobs:
            collect(run_task(*job))
    else:
        _run_pool(jobs, int(workers), collect)
    return [done[h] for h in sorted(done)]


def _pool_call(args: tuple) -> dict:
    return run_task(*args)


def _run_pool(jobs: list[tuple], workers: int, collect: Callable[[dict], None]) -> None:
    # spawn: a fresh interpreter per worker, so no pybullet client or OpenGL state is
    # inherited through fork; each worker opens its own DIRECT client on first use.
    ctx = multiprocessing.get_context('spawn')
    with ctx.Pool(min(workers, len(jobs))) as pool:
        for result in pool.imap_unordered(_pool_call, jobs):
            collect(result)


def ray_available() -> bool:
    """Whether Ray can be imported."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _run_ray(jobs: list[tuple], address: str, workers: int,
             collect: Callable[[dict], None]) -> None:
    try:
        import ray
    except ImportError as err:
        raise RuntimeError('--ray needs the ray package (pip install ray==2.61.0); it is '
                           'not importable in this environment') from err
    started = not ray.is_initialized()
    if started:
        kwargs = {'num_cpus': workers} if address == 'local' else {}
        # The package must be importable on every node: a local instance inherits this
        # environment (PYTHONPATH of the sourced workspace); remote nodes need it installed.
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 runtime_env={'env_vars': {'PYTHONPATH': os.environ.get('PYTHONPATH', '')}},
                 **kwargs)
    try:
        remote = ray.remote(num_cpus=1, max_retries=2)(run_task)
        pending = [remote.remote(*job) for job in jobs]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                collect(ray.get(ref))
    finally:
        if started:
            ray.shutdown()


def rows_from_results(results: Iterable[dict]) -> list[dict]:
    """All rollout rows of the successful heaps, sorted by (heap_id, policy)."""
    rows = [row for r in results if r.get('ok') for row in r['rows']]
    return sorted(rows, key=lambda row: (int(row['heap_id']), str(row['policy'])))
