"""Every node's executor: rclpy's MultiThreadedExecutor without its busy re-submit loop.

rclpy's ``Executor._wait_for_ready_callbacks`` yields every task that is "not executing
and not done" before it waits. In a MultiThreadedExecutor a task it just submitted to
the thread pool is exactly that until a worker starts it, so the spinning thread yields
it again at once, submits it again, and loops without waiting, holding the GIL, while
the workers wait for the GIL to start anything (ros2/rclpy#1452, fixed upstream by
ros2/rclpy#1547 in rolling; not in the Jazzy rclpy used here). Measured here: one
125 Hz /joint_states subscription took 100 % of a core and got 27 messages/s; the
real-mode driver (subscription, 50 Hz monitor timer, action server) used ~90 % of a
core while idle and went 0.2-1 s without taking a joint state, so pushes failed as
"joint states stale" with the controller publishing steadily.

:class:`SteadyMultiThreadedExecutor` submits a task once and, when rclpy yields it
again while it still waits in the pool's queue, waits for a worker to start it instead
of submitting it again. Everything else is MultiThreadedExecutor's (with rclpy's fix the
wait is never reached).
"""

import threading

from rclpy.executors import (ConditionReachedException, ExternalShutdownException,
                             MultiThreadedExecutor, ShutdownException, TimeoutException)

#: Seconds the spinning thread waits for a worker to start a task it yielded again
#: (then it looks for work again; the wait ends as soon as a worker starts the task).
QUEUED_WAIT = 0.05


class SteadyMultiThreadedExecutor(MultiThreadedExecutor):
    """MultiThreadedExecutor that never submits a task still queued (see module doc)."""

    def __init__(self, num_threads=None, *, context=None):
        super().__init__(num_threads, context=context)
        self._queued = {}  # task -> threading.Event set when a worker starts it
        self._queued_lock = threading.Lock()

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        try:
            handler, _entity, _node = self.wait_for_ready_callbacks(
                timeout_sec, None, wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            return
        with self._queued_lock:
            if handler.done():
                # rclpy checked it before a worker finished it (its generator yields
                # from a list it checked earlier): nothing is left to run.
                return
            started = self._queued.get(handler)
            if started is None:
                self._queued[handler] = started = threading.Event()
                queued_before = False
            else:
                queued_before = True
        if queued_before:
            # Yielded again while it waits for a worker: let a worker take it.
            started.wait(QUEUED_WAIT)
            return
        self._executor.submit(self._run, handler, started)
        self._futures.append(handler)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                future.result()  # raise any exceptions, as MultiThreadedExecutor does

    def _run(self, handler, started: threading.Event) -> None:
        started.set()
        try:
            handler()
        finally:
            # A coroutine that awaits is yielded again later: submit it again then.
            with self._queued_lock:
                self._queued.pop(handler, None)


__all__ = ['SteadyMultiThreadedExecutor']
