"""How cell_cycle_node waits on the graph (rclpy): futures with timeouts, scenes, goals,
and the nodes it calls held for while they are lost (:class:`push_cell.watch.NodeGuard`).

:class:`CycleWaits` is a mixin of :class:`push_cell.cell_cycle_node.CellCycleNode`: it
uses the node's clients, parameters, guard, degraded states and stop flags.
"""

import threading
import time
from typing import Optional

from action_msgs.srv import CancelGoal
from push_cell.capture import capture_request, earliest_frame_ns
from push_cell.step import StepError
from push_cell.watch import arm_may_be_away, NodeTrouble, SERVERS
from push_ros.conversions import stamp_ns_from_msg


class StopRequested(Exception):
    """/cell_cycle/stop or /cell_cycle/stop_now while the cycle waited between actions."""


class CycleWaits:
    """The waiting half of the cell cycle node (see the module docstring)."""

    # ------------------------------------------------------------------ watching nodes
    def _needed(self) -> tuple:
        """The nodes a step may call."""
        nodes = ['grasp_quality_node', 'driver_node']
        if self.params.decision != 'grasp_only':
            nodes.append('planner_node')
        return tuple(nodes)

    def _say(self, level: str, text: str) -> None:
        """The guard's log (rclpy refuses one call site logging at two severities)."""
        if level == 'warning':
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def _check_node(self, node: Optional[str], doing: str, in_flight: bool = True) -> bool:
        """:meth:`push_cell.watch.NodeGuard.check` now: True while ``node`` is lost."""
        self.guard.node_wait = self.params.node_wait
        return self.guard.check(node, doing, time.monotonic(), in_flight)

    def _notice_lost_nodes(self) -> None:
        """Every 0.25 s: a node lost is on /diagnostics at once, whatever the cycle does."""
        try:
            if self.guard.notice(self._needed(), time.monotonic()):
                self._publish_diagnostics()
        except Exception as err:  # noqa: B902 - a timer must not end the process
            self.get_logger().error(f'watching the nodes failed: {err!r}')

    def _hold_for_nodes(self) -> None:
        """Before a step: hold while a node the step needs is lost; notice restarts."""
        for node in self._needed():
            self._hold_for(node, 'before the next step')

    def _hold_for(self, node: Optional[str], doing: str) -> bool:
        """Hold while ``node`` is lost (nothing of the cycle's in flight there); a stop
        ends the wait (StopRequested). True when it held."""
        held = False
        while self._check_node(node, doing, in_flight=False):
            held = True
            if self._stop.wait(0.1):
                raise StopRequested()
        return held

    # ------------------------------------------------------------------ waiting
    def _wait(self, future, timeout: float, what: str, node: Optional[str] = None):
        """The future's result within ``timeout`` s; while ``node`` is lost the clock
        stops (the cycle holds, WARN) and a restart of it raises NodeTrouble."""
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        doing = f'during {what}'
        deadline = time.monotonic() + timeout
        while not done.wait(0.1):
            now = time.monotonic()
            if self._check_node(node, doing):
                deadline = max(deadline, now + 1.0)
            elif now >= deadline:
                raise TimeoutError(f'no answer from {what} within {timeout:.0f} s')
        result = future.result()
        if result is None:
            raise TimeoutError(f'{what} gave no answer (lost response)')
        return result

    def _call(self, client, request, name: str):
        """An idempotent service call, retried ``retries`` times when no answer comes."""
        timeout = self.params.service_timeout
        node = SERVERS.get(name)
        self._check_node(node, f'before {name}', in_flight=False)
        if not client.wait_for_service(timeout_sec=timeout):
            raise StepError(f'service {name} not available after {timeout:.0f} s')
        errors = []
        try:
            for attempt in range(self.params.retries + 1):
                try:
                    return self._wait(client.call_async(request), timeout, name, node)
                except TimeoutError as err:
                    errors.append(str(err))
                    if attempt == self.params.retries:
                        break   # the last attempt: no retry to announce
                    self.get_logger().warning(f'{err}; retrying')
                    self.degraded.set('retry', f'retrying {name} ({attempt + 1} of '
                                      f'{self.params.retries}): {err}', time.monotonic())
        finally:
            self.degraded.clear('retry', time.monotonic())
        raise StepError(f'{name}: {errors[-1]} ({len(errors)} attempts)')

    def _execute(self, client, goal, name: str) -> tuple[bool, str]:
        """Send an action goal (never retried: motion is not idempotent); its result.

        A failed goal after which the arm may not be home (:func:`push_cell.watch.
        arm_may_be_away`: the real driver held it where it was) stops the cycle with
        StepError: it never captures or plans with the arm in the bin or the view."""
        timeout = self.params.motion_timeout
        node = SERVERS.get(name)
        kind, self._action = self._action, None  # counted once the goal is sent
        start = time.monotonic()
        if self._hold_for(node, f'before {name}'):   # the driver lost: hold, as a step does
            # The decision's scene is from before the loss (up to node_wait old; the
            # heap may have been touched meanwhile): decide again on a fresh one.
            raise NodeTrouble(f'{node} was lost before {name} ({time.monotonic() - start:.1f}'
                              ' s): no goal sent; deciding again on a fresh scene',
                              fatal=False)
        if not client.wait_for_server(timeout_sec=self.params.service_timeout):
            raise StepError(f'action {name} not available')
        with self._lock:
            if self._stop.is_set():     # a stop since the decision: no goal is sent
                raise StopRequested()
            self._goal_name = name  # in flight from here: a stop names it
            self._action = kind
        self._frames_after_ns = None  # frames taken while the arm moves are not the cycle's
        try:
            ok, message = self._run_goal(client, goal, name, node, timeout)
        finally:
            with self._lock:
                self._goal, self._goal_name = None, ''
        if not self._stop_now and arm_may_be_away(
                None if node is None else self.watch.last(node), ok, message):
            raise StepError(f'{name} failed and the arm may not be home ({message}): the '
                            'cycle stops before it captures or plans with the arm in the '
                            'bin; bring the arm home, then start a new run')
        return ok, message

    def _run_goal(self, client, goal, name: str, node: Optional[str], timeout: float):
        """The goal's (success, message). A restart of its server meanwhile is fatal
        (NodeTrouble): the arm may be anywhere; during the goal request the new process
        may have taken the goal, so every goal of the action is cancelled first."""
        try:
            handle = self._wait(client.send_goal_async(goal), self.params.service_timeout,
                                f'{name} goal', node)
        except TimeoutError as err:
            raise StepError(f'{err}: the driver may have accepted the goal and be moving; '
                            f'{self._cancel_all(name)}') from None
        except NodeTrouble as trouble:
            raise NodeTrouble(f'{trouble}; {self._cancel_all(name)}', fatal=True) from None
        if not handle.accepted:  # nothing moved: a refusal, not a failed motion
            kind = 'grasp' if 'grasp' in name else 'push'
            return False, (f'{kind} refused: {name} rejected the goal (the driver is '
                           'inactive or busy; nothing moved)')
        with self._lock:
            self._goal = handle
        if self._stop_now:      # stop_now's cancel may have reached the server first
            handle.cancel_goal_async()
        try:
            result = self._wait(handle.get_result_async(), timeout, f'{name} result', node)
        except TimeoutError as err:
            handle.cancel_goal_async()
            raise StepError(f'{err}; asked {node or "the server"} to cancel the goal') from None
        except NodeTrouble as trouble:    # the goal died with the old process
            if trouble.fatal:
                raise
            raise NodeTrouble(f'{trouble}; the arm may be anywhere', fatal=True) from None
        message = result.result.message
        if self._stop_now and not result.result.success:
            message = f'cancelled by /cell_cycle/stop_now: {message}'
        return bool(result.result.success), message

    def _cancel_all(self, name: str, period: float = 0.5) -> str:
        """Ask action server ``name`` to cancel all its goals, every ``period`` s for
        ``service_timeout`` s or until it reports one cancelling; says what happened."""
        client = self._cancel_clients[name]
        window = self.params.service_timeout
        deadline = time.monotonic() + window
        answers = 0
        while True:
            try:
                answer = self._wait(client.call_async(CancelGoal.Request()),
                                    min(window, 2.0), f'{name} cancel')
                answers += 1
                if answer.goals_canceling:
                    return (f'it cancelled {len(answer.goals_canceling)} goal(s) when asked '
                            f'to cancel all')
            except TimeoutError:
                pass
            if time.monotonic() >= deadline:
                return (f'asked to cancel all its goals for {window:.0f} s, it reported none '
                        f'({answers} answers)')
            time.sleep(period)

    def _fresh_scene(self, after_ns: int, stoppable: bool = True):
        """The first scene whose cloud was captured at or after ``after_ns`` (node clock).

        Calls the capture service (if any) first and again every ``capture_retry``
        seconds without such a scene (a lost cloud); waits on the scene callback. Clouds
        segmentation_node rejects meanwhile are counted and named (``/perception/
        rejected``). ``stoppable``: a stop request ends the wait (StopRequested).
        """
        self._waiting_since = time.monotonic()
        self._frames_after_ns = after_ns
        try:
            return self._wait_for_scene(after_ns, stoppable)
        finally:
            self._waiting_since = None
            now = time.monotonic()
            self.degraded.clear('frames', now)
            self.degraded.clear('capture', now)

    def _wait_for_scene(self, after_ns: int, stoppable: bool):
        """A scene of a cloud acquired after the motion (:mod:`push_cell.capture`)."""
        deadline = time.monotonic() + self.params.scene_timeout
        retry = self.params.capture_retry or float('inf')
        next_capture = time.monotonic() if self.capture is not None else float('inf')
        driver = SERVERS['/capture'] if self.capture is not None else None
        captures = 0
        first_trigger = None
        self._capture_answer = ''
        with self._scene_ready:
            while True:
                if stoppable and self._stop.is_set():
                    raise StopRequested()
                earliest = earliest_frame_ns(after_ns, self.params.frame_acquisition_time,
                                             first_trigger)
                scene = self._scene
                if scene is not None and stamp_ns_from_msg(scene.header.stamp) >= earliest:
                    return scene
                now = time.monotonic()
                if self._check_node(driver, 'while the cycle waits for a scene',
                                    in_flight=False):
                    deadline = max(deadline, now + 1.0)
                elif now >= deadline:
                    rejected = (f'; {self.frames_rejected} frames rejected this run, the last: '
                                f'{self._last_rejection}' if self._last_rejection else '')
                    raise StepError(f'no scene captured after the last motion within '
                                    f'{self.params.scene_timeout:.0f} s{rejected}'
                                    f'{self._capture_answer}')
                if self.capture is not None and now >= next_capture:
                    if self.capture.service_is_ready():
                        if first_trigger is None:
                            first_trigger = self.get_clock().now().nanoseconds
                        self.capture.call_async(capture_request(self._capture_type)) \
                            .add_done_callback(self._on_capture_answer)
                        captures += 1
                    else:
                        self._capture_answer = f' ({self.params.capture_service} not served)'
                    if captures > 1:
                        self.degraded.set('capture', f'capture retried: {captures - 1} '
                                          f'times without a scene after the last motion', now)
                    next_capture = now + retry
                self._scene_ready.wait(max(0.0, min(deadline, next_capture, now + 0.25) - now))

    def _on_capture_answer(self, future) -> None:
        """Keep why a capture failed (e.g. the PhoXi not ACTIVE) for the stop message."""
        answer = future.result()
        if answer is not None and not answer.success:
            self._capture_answer = (f' ({self.params.capture_service} answered: '
                                    f'{answer.message})')
            self.get_logger().warning(f'capture failed: {answer.message}')
