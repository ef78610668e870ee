"""cell_cycle_node: grasp when a grasp is good, push when it pays, until the bin is clear.

One cycle step: capture -> a ``/perception/objects`` scene captured after the last motion
ended -> ``/evaluate_grasps`` on that scene -> decide (:mod:`push_cell.decision`) ->
``/execute_grasp`` with the best grasp, or ``/plan_push`` + ``/execute_push`` -> repeat
(the step is :func:`push_cell.step.cycle_step`, with this node as its IO),
until the bin is seen empty, ``max_consecutive_failures`` failed actions in a row, or
``max_actions``. ``/cell_cycle/start`` and ``/cell_cycle/stop`` (std_srvs/Trigger) start
and stop it; ``/cell_cycle/status`` (push_interfaces/CycleStatus) reports progress.
The same node drives the sim driver and the real one: it only uses their interfaces.
``/diagnostics`` (about 1 Hz, ``cell_cycle_node: /perception/objects``): scene rate and
age, actions processed and failed, the last failure, WARN after a failed action, STALE
while the running cycle waits for a scene longer than 5 s (:func:`push_cell.cycle.
cycle_health`).

Threads: the executor (two threads, one reentrant group) runs callbacks; the cycle runs in
a worker thread of its own and waits on futures with timeouts, so a lost answer is
reported, never waited on for ever.

A motion goal is never re-sent. When its goal request gets no answer within
``service_timeout`` (a lost response: the driver may have accepted it and be moving),
the node asks that action server to cancel all its goals (the action protocol's cancel
request with a zero goal id and stamp), again every 0.5 s for ``service_timeout``
seconds unless one is cancelled (a goal accepted late is caught too), and the cycle
stops with a message saying so: it never captures or decides while the arm may move.
"""

import sys
import threading
import time

from action_msgs.srv import CancelGoal
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from push_cell import decision as dec
from push_cell.capture import capture_request, earliest_frame_ns, service_type
from push_cell.cycle import (cycle_health, cycle_monitor, CycleCounters, SCENE_STALE_AFTER,
                             stop_reason)
from push_cell.params import CycleParams, PARAM_NAMES, params_from_values
from push_cell.step import (clip_quality, cycle_step, Evaluation, MissedGrasps, NothingToDo,
                            PlanAnswer)
from push_core.params import declare_from_defaults
from push_interfaces.action import ExecuteGrasp, ExecutePush
from push_interfaces.msg import CycleStatus, SegmentedScene
from push_interfaces.srv import EvaluateGrasps, PlanPush
from push_perception.conversions import points_from_cloud_msg
from push_ros.conversions import diagnostic_array_from_report, stamp_ns_from_msg
from push_ros.node_runner import run_node
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_srvs.srv import Trigger

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class StepError(RuntimeError):
    """A step of the cycle could not be done (no answer, refused input); the message says."""


def centroids(scene) -> list:
    """(n, 3) list of the scene's object centroids."""
    return [[o.centroid.x, o.centroid.y, o.centroid.z] for o in scene.objects]


def target_points(scene, object_id: int) -> np.ndarray:
    """(n, 3) points of the scene's object ``object_id`` (every object's when none has it).

    Raises ValueError when a cloud cannot be decoded (the step refuses the scene).
    """
    objects = [o for o in scene.objects if o.id == object_id] or list(scene.objects)
    clouds = [points_from_cloud_msg(o.points) for o in objects]
    return np.concatenate(clouds) if clouds else np.zeros((0, 3))


def push_ends(push) -> tuple:
    """(start, end, object_id) of a PushAction."""
    return ((push.start.x, push.start.y, push.start.z), (push.end.x, push.end.y, push.end.z),
            int(push.object_id))


class CellCycleNode(Node):
    """The ROS shell around :func:`push_cell.step.cycle_step` (its :class:`~push_cell.step.
    CycleIO`: the service and action calls) and :mod:`push_cell.cycle`."""

    def __init__(self, **node_kwargs):
        super().__init__('cell_cycle_node', **node_kwargs)
        values = declare_from_defaults(self, CycleParams(), PARAM_NAMES)
        self.params = params_from_values(values)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        group = ReentrantCallbackGroup()
        self._scene_ready = threading.Condition()
        self._scene = None
        self.create_subscription(SegmentedScene, '/perception/objects', self._on_scene, 10,
                                 callback_group=group)
        self.status_pub = self.create_publisher(CycleStatus, '/cell_cycle/status', LATCHED)
        self.evaluate_client = self.create_client(EvaluateGrasps, '/evaluate_grasps',
                                                  callback_group=group)
        self.plan_client = self.create_client(PlanPush, '/plan_push', callback_group=group)
        self.capture, self._capture_type, self._capture_error = None, None, ''
        self._capture_answer = ''
        if self.params.capture_service:
            try:
                self._capture_type = service_type(self.params.capture_type)
                self.capture = self.create_client(self._capture_type,
                                                  self.params.capture_service,
                                                  callback_group=group)
            except ValueError as err:
                self._capture_error = str(err)
                self.get_logger().error(f'{err}: the cycle cannot capture and will not start')
        self.push_action = ActionClient(self, ExecutePush, '/execute_push',
                                        callback_group=group)
        self.grasp_action = ActionClient(self, ExecuteGrasp, '/execute_grasp',
                                         callback_group=group)
        # Cancel-all requests for a goal whose acceptance never reached us (made now, so
        # the servers know them before they are needed).
        self._cancel_clients = {
            name: self.create_client(CancelGoal, f'{name}/_action/cancel_goal',
                                     callback_group=group)
            for name in ('/execute_push', '/execute_grasp')}
        self.create_service(Trigger, '/cell_cycle/start', self._on_start, callback_group=group)
        self.create_service(Trigger, '/cell_cycle/stop', self._on_stop, callback_group=group)
        self.counters = CycleCounters()
        self.misses = MissedGrasps()
        self.state = 'idle'
        self.last = dec.Decision('', '')
        self.last_quality = 0.0
        self._stop = threading.Event()
        self._worker = None
        self._goal = None
        self.health = cycle_monitor()
        self.health.start(self.get_clock().now().nanoseconds)
        self._waiting_since = None  # monotonic s since the cycle waits for a scene
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self._publish_diagnostics,
                          callback_group=MutuallyExclusiveCallbackGroup())
        self._publish_status()
        self.get_logger().info(
            f'cell cycle ready: decision {self.params.decision}, policy {self.params.policy}, '
            f'threshold {self.params.quality_threshold}; call /cell_cycle/start')
        if self.params.autostart:
            self._start()

    # ------------------------------------------------------------------ callbacks
    def _on_set_parameters(self, changes) -> SetParametersResult:
        if self.state == 'running':
            return SetParametersResult(successful=False,
                                       reason='stop the cycle before changing parameters')
        fixed = [p.name for p in changes if p.name in ('capture_service', 'capture_type')]
        if fixed:
            return SetParametersResult(successful=False, reason=(
                f'{fixed[0]} is read at start-up; restart the node to change it'))
        try:
            self.params = params_from_values({p.name: p.value for p in changes}, self.params)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _on_scene(self, msg: SegmentedScene) -> None:
        self.health.input(stamp_ns_from_msg(msg.header.stamp), self.get_clock().now().nanoseconds)
        with self._scene_ready:
            self._scene = msg
            self._scene_ready.notify_all()

    def _on_start(self, request, response):
        response.success, response.message = self._start()
        return response

    def _on_stop(self, request, response):
        if self.state != 'running':
            response.success, response.message = False, f'the cycle is {self.state}'
            return response
        self._stop.set()
        with self._scene_ready:
            self._scene_ready.notify_all()
        goal = self._goal
        if goal is not None:
            goal.cancel_goal_async()
        response.success, response.message = True, 'stopping after the current action'
        return response

    def _start(self) -> tuple[bool, str]:
        if self.state == 'running':
            return False, 'the cycle is already running'
        if self._capture_error:
            return False, f'cannot capture: {self._capture_error}'
        self.counters = CycleCounters()
        self.misses = MissedGrasps()
        self._stop.clear()
        self.state = 'running'
        self._publish_status()
        self._worker = threading.Thread(target=self._run, name='cell_cycle', daemon=True)
        self._worker.start()
        return True, 'cycle started'

    # ------------------------------------------------------------------ the cycle
    def _run(self) -> None:
        reason = 'stopped by /cell_cycle/stop'
        motion_end = self.get_clock().now().nanoseconds
        try:
            while not self._stop.is_set() and rclpy.ok(context=self.context):
                scene = self._fresh_scene(motion_end)
                why = stop_reason(self.counters, len(scene.objects), self.params.max_actions,
                                  self.params.max_consecutive_failures)
                if why is not None:
                    reason = why
                    break
                self._step(scene)
                motion_end = self.get_clock().now().nanoseconds
                self._publish_status()
        except NothingToDo as done:
            reason = str(done)
        except StepError as err:
            reason = f'stopped: {err}'
            self._failed(reason)
        except Exception as err:  # noqa: B902 - the node must survive; the log says why
            reason = f'stopped by an unexpected error: {err!r}'
            self._failed(reason)
        c = self.counters
        # Logged before the final status goes out: whoever sees 'stopped' finds the log.
        self.get_logger().info(
            f'cycle ended ({reason}): {c.picks} picks, {c.pushes} pushes, {c.failures} '
            f'failures, {c.actions} actions, {c.picks_per_action:.3f} picks per action')
        self.last = dec.Decision('stop', reason)
        self.state = 'stopped'
        self._publish_status()

    def _step(self, scene) -> None:
        """One :func:`push_cell.step.cycle_step` with this node as its IO; log it."""
        step = cycle_step(self, scene, self.params, self.counters, self.misses)
        self.last = step.decision
        if step.action == 'grasp':
            g = step.target
            self.get_logger().info(
                f'grasp {g.kind} on object {g.object_id} (q {g.quality:.3f}; '
                f'{step.decision.reason}): {"picked" if step.success else "missed"} - '
                f'{step.message}')
            return
        push = step.target
        self.get_logger().info(
            f'push {push.policy} on object {push.object_id} ({step.decision.reason}): '
            f'{"executed" if step.success else "failed"}'
            f'{"" if step.moved is not False else ", moved nothing"} - {step.message}')

    # ------------------------------------------------------------------ CycleIO
    def evaluate(self, scene) -> Evaluation:
        """/evaluate_grasps on ``scene``; StepError when refused."""
        quality = self._call(self.evaluate_client, EvaluateGrasps.Request(
            scene=scene, grasps_per_object=self.params.grasps_per_object), '/evaluate_grasps')
        if not quality.success:
            raise StepError(f'/evaluate_grasps refused the scene: {quality.message}')
        self.last_quality = clip_quality(quality.overall_quality)
        return Evaluation(float(quality.overall_quality), tuple(quality.best_grasps),
                          tuple(g.quality for g in quality.best_grasps))

    def plan(self, scene, policy: str) -> PlanAnswer:
        """/plan_push of ``policy`` on ``scene``."""
        plan = self._call(self.plan_client, PlanPush.Request(policy=policy, scene=scene),
                          '/plan_push')
        return PlanAnswer(bool(plan.success), plan.push if plan.success else None,
                          float(plan.push.score), plan.message)

    def grasp(self, grasp) -> tuple[bool, str]:
        """/execute_grasp; counted on /diagnostics."""
        start = time.perf_counter()
        ok, message = self._execute(self.grasp_action, ExecuteGrasp.Goal(grasp=grasp),
                                    '/execute_grasp')
        self.health.processed(time.perf_counter() - start, self.get_clock().now().nanoseconds,
                              '' if ok else f'grasp missed: {message}')
        return ok, message

    def push(self, push) -> tuple[bool, str]:
        """/execute_push; counted on /diagnostics."""
        start = time.perf_counter()
        ok, message = self._execute(self.push_action, ExecutePush.Goal(push=push),
                                    '/execute_push')
        self.health.processed(time.perf_counter() - start, self.get_clock().now().nanoseconds,
                              '' if ok else f'push failed: {message}')
        return ok, message

    def scene_after_push(self):
        """The first scene captured after the push ended."""
        return self._fresh_scene(self.get_clock().now().nanoseconds)

    @staticmethod
    def centroids(scene) -> list:
        return centroids(scene)

    @staticmethod
    def target_points(scene, object_id: int):
        try:
            return target_points(scene, object_id)
        except ValueError as err:
            raise StepError(f'the points of object {object_id} cannot be read: {err}') from None

    @staticmethod
    def push_ends(push) -> tuple:
        return push_ends(push)

    def _failed(self, reason: str) -> None:
        """A step that ended the cycle counts as a failed action on /diagnostics."""
        self.health.processed(0.0, self.get_clock().now().nanoseconds, reason)

    def _publish_diagnostics(self) -> None:
        try:
            now = self.get_clock().now()
            since = self._waiting_since
            waiting = None if since is None else time.monotonic() - since
            status = cycle_health(self.health.report(now.nanoseconds), self.state, waiting,
                                  min(SCENE_STALE_AFTER, self.params.scene_timeout))
            self.diagnostics_pub.publish(diagnostic_array_from_report(
                status, f'{self.get_name()}: /perception/objects', 'cell', now.to_msg()))
        except Exception as err:  # noqa: B902 - diagnostics must not end the process
            self.get_logger().error(f'/diagnostics failed: {err!r}')

    # ------------------------------------------------------------------ waiting
    def _wait(self, future, timeout: float, what: str):
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            raise TimeoutError(f'no answer from {what} within {timeout:.0f} s')
        result = future.result()
        if result is None:
            raise TimeoutError(f'{what} gave no answer (lost response)')
        return result

    def _call(self, client, request, name: str):
        """An idempotent service call, retried ``retries`` times when no answer comes."""
        timeout = self.params.service_timeout
        if not client.wait_for_service(timeout_sec=timeout):
            raise StepError(f'service {name} not available after {timeout:.0f} s')
        errors = []
        for _ in range(self.params.retries + 1):
            try:
                return self._wait(client.call_async(request), timeout, name)
            except TimeoutError as err:
                errors.append(str(err))
                self.get_logger().warning(f'{err}; retrying')
        raise StepError(f'{name}: {errors[-1]} ({len(errors)} attempts)')

    def _execute(self, client, goal, name: str) -> tuple[bool, str]:
        """Send an action goal (never retried: motion is not idempotent); its result."""
        timeout = self.params.motion_timeout
        if not client.wait_for_server(timeout_sec=self.params.service_timeout):
            raise StepError(f'action {name} not available')
        try:
            handle = self._wait(client.send_goal_async(goal), self.params.service_timeout,
                                f'{name} goal')
        except TimeoutError as err:
            raise StepError(f'{err}: the driver may have accepted the goal and be moving; '
                            f'{self._cancel_all(name)}') from None
        if not handle.accepted:
            return False, f'{name} rejected the goal'
        self._goal = handle
        try:
            result = self._wait(handle.get_result_async(), timeout, f'{name} result')
        except TimeoutError as err:
            handle.cancel_goal_async()
            raise StepError(str(err)) from None
        finally:
            self._goal = None
        return bool(result.result.success), result.result.message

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

    def _fresh_scene(self, after_ns: int):
        """The first scene whose cloud was captured at or after ``after_ns`` (node clock).

        Calls the capture service (if any) first and again every ``capture_retry``
        seconds without such a scene (a lost cloud); waits on the scene callback.
        """
        self._waiting_since = time.monotonic()
        try:
            return self._wait_for_scene(after_ns)
        finally:
            self._waiting_since = None

    def _wait_for_scene(self, after_ns: int):
        """A scene of a cloud acquired after the motion (:mod:`push_cell.capture`)."""
        deadline = time.monotonic() + self.params.scene_timeout
        retry = self.params.capture_retry or float('inf')
        next_capture = time.monotonic() if self.capture is not None else float('inf')
        first_trigger = None
        self._capture_answer = ''
        with self._scene_ready:
            while True:
                if self._stop.is_set():
                    raise StepError('stopped by /cell_cycle/stop')
                earliest = earliest_frame_ns(after_ns, self.params.frame_acquisition_time,
                                             first_trigger)
                scene = self._scene
                if scene is not None and stamp_ns_from_msg(scene.header.stamp) >= earliest:
                    return scene
                now = time.monotonic()
                if now >= deadline:
                    raise StepError(f'no scene captured after the last motion within '
                                    f'{self.params.scene_timeout:.0f} s'
                                    f'{self._capture_answer}')
                if self.capture is not None and now >= next_capture:
                    if self.capture.service_is_ready():
                        if first_trigger is None:
                            first_trigger = self.get_clock().now().nanoseconds
                        self.capture.call_async(capture_request(self._capture_type)) \
                            .add_done_callback(self._on_capture_answer)
                    else:
                        self._capture_answer = f' ({self.params.capture_service} not served)'
                    next_capture = now + retry
                self._scene_ready.wait(min(deadline, next_capture) - now)

    def _on_capture_answer(self, future) -> None:
        """Keep why a capture failed (e.g. the PhoXi not ACTIVE) for the stop message."""
        answer = future.result()
        if answer is not None and not answer.success:
            self._capture_answer = (f' ({self.params.capture_service} answered: '
                                    f'{answer.message})')
            self.get_logger().warning(f'capture failed: {answer.message}')

    def _publish_status(self) -> None:
        c = self.counters
        msg = CycleStatus(state=self.state, actions=c.actions, picks=c.picks,
                          grasp_failures=c.grasp_failures, pushes=c.pushes,
                          pushes_without_motion=c.pushes_without_motion,
                          pushes_without_contact=c.pushes_without_contact, failures=c.failures,
                          consecutive_failures=c.consecutive_failures,
                          last_decision=self.last.action, last_reason=self.last.reason,
                          last_quality=float(self.last_quality))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


def main(args=None) -> int:
    return run_node(CellCycleNode, args, name='cell_cycle_node',
                    on_shutdown=lambda node: node._stop.set())


if __name__ == '__main__':
    sys.exit(main())
