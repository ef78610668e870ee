"""cell_cycle_node: grasp when a grasp is good, push when it pays, until the bin is clear.

One cycle step: capture -> a ``/perception/objects`` scene captured after the last motion
ended -> ``/evaluate_grasps`` on that scene -> decide (:mod:`push_cell.decision`) ->
``/execute_grasp`` with the best grasp, or ``/plan_push`` + ``/execute_push`` -> repeat
(the step is :func:`push_cell.step.cycle_step`, with this node as its IO),
until the bin is seen empty (an empty scene confirmed by a second capture),
``max_consecutive_failures`` failed actions in a row, or ``max_actions``.
``/cell_cycle/start`` and ``/cell_cycle/stop`` (std_srvs/Trigger; stop after the current
action) start and stop it, ``/cell_cycle/stop_now`` cancels the running motion;
``/cell_cycle/status`` (push_interfaces/CycleStatus) reports progress. The same node
drives the sim driver and the real one: it only uses their interfaces.
``/diagnostics`` (about 1 Hz, ``cell_cycle_node: /perception/objects``): scene rate and
age, actions processed and failed, the last failure, what is degraded; ERROR when a fault
stopped the cycle, STALE while the running cycle waits for a scene longer than 5 s, WARN
while degraded or after a failed action (:func:`push_cell.cycle.cycle_health`).

The nodes it calls are watched through their own ``/diagnostics`` (:mod:`push_cell.
watch`): one silent for ``node_timeout`` s is lost (the cycle holds, WARN, for up to
``node_wait`` s, then stops with ERROR); one heard with a new ``session`` restarted (the
request or goal it had is counted as failed, naming the node); a driver heard with a new
``world`` reset its heap (the cycle stops with ERROR: the bin it was clearing is gone).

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

import math
import sys
import threading
import time

from action_msgs.srv import CancelGoal
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from push_cell import decision as dec
from push_cell.capture import service_type
from push_cell.cycle import (cycle_health, cycle_monitor, CycleCounters, SCENE_STALE_AFTER,
                             stop_reason)
from push_cell.params import CycleParams, PARAM_NAMES, params_from_values
from push_cell.step import (clip_quality, cycle_step, Evaluation, MissedGrasps, NothingToDo,
                            PlanAnswer, StepError)
from push_cell.waits import CycleWaits, StopRequested
from push_cell.watch import (Degraded, node_of_status, NodeGuard, NodeRetries, NodeTrouble,
                             SERVERS, ServerWatch)
from push_core.health import CauseLatch
from push_core.params import declare_from_defaults
from push_interfaces.action import ExecuteGrasp, ExecutePush
from push_interfaces.msg import CycleStatus, FrameRejection, SegmentedScene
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
#: Steps in a row interrupted by a lost or restarted node (each retried with a fresh
#: scene) after which the cycle stops: a node that fails on this heap every time (a
#: crash, a respawn) would otherwise keep it retrying without ever counting an action.
MAX_NODE_RETRIES = 3


def object_centroids(scene) -> list:
    """[(id, (x, y, z))] of the scene's objects."""
    return [(o.id, (o.centroid.x, o.centroid.y, o.centroid.z)) for o in scene.objects]


def centroids(scene) -> list:
    """(n, 3) list of the scene's object centroids."""
    return [list(c) for _, c in object_centroids(scene)]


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


class CellCycleNode(CycleWaits, Node):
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
        self.create_service(Trigger, '/cell_cycle/stop_now', self._on_stop_now,
                            callback_group=group)
        self.counters = CycleCounters()
        self.misses = MissedGrasps()
        self.state = 'idle'
        self.run = 0
        self.last = dec.Decision('', '')
        self.last_quality = 0.0
        self._lock = threading.Lock()  # start, stop and the end of a run
        self._stop = threading.Event()
        self._stop_now = False
        self._worker = None
        self._goal = None
        self._goal_name = ''
        self._action = None  # what the step is doing: None, 'grasp', 'push', 'pushed'
        self._fault = None  # why a fault stopped the cycle (ERROR until the next start)
        self.health = cycle_monitor()
        self.health.start(self.get_clock().now().nanoseconds)
        self._waiting_since = None  # monotonic s since the cycle waits for a scene
        # Frames stamped after this (the last motion's end; None during a motion) are the
        # cycle's: their rejections count in frames_rejected.
        self._frames_after_ns = None
        self.frames_rejected = 0
        self.empty_contradicted = 0
        self._last_rejection = ''
        self._rejection_latch = CauseLatch(hold=10.0)
        self.watch = ServerWatch(self.params.node_timeout)
        self.degraded = Degraded(recent=10.0)
        self.guard = NodeGuard(self.watch, self.degraded, self.params.node_wait, self._say)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50,
                                 callback_group=group)
        self.create_subscription(FrameRejection, '/perception/rejected', self._on_rejected, 50,
                                 callback_group=group)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        timers = MutuallyExclusiveCallbackGroup()
        self.create_timer(1.0, self._publish_diagnostics, callback_group=timers)
        self.create_timer(0.25, self._notice_lost_nodes, callback_group=timers)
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
        if hasattr(self, 'watch'):
            self.watch.timeout = self.params.node_timeout
        return SetParametersResult(successful=True)

    def _on_scene(self, msg: SegmentedScene) -> None:
        self.health.input(stamp_ns_from_msg(msg.header.stamp), self.get_clock().now().nanoseconds)
        with self._scene_ready:
            self._scene = msg
            self._scene_ready.notify_all()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """Every node's status is its heartbeat, with its session and world."""
        now = time.monotonic()
        for status in msg.status:
            node = node_of_status(status.name)
            if node == self.get_name():
                continue
            values = {kv.key: kv.value for kv in status.values}
            self.watch.heard(node, now, values.get('session', ''), values.get('world', ''),
                             stamp_ns_from_msg(msg.header.stamp), status.hardware_id)

    def _on_rejected(self, msg: FrameRejection) -> None:
        """A cloud segmentation_node skipped: counted when it was taken after the last
        motion (a frame the cycle could have used)."""
        after = self._frames_after_ns
        stamp = stamp_ns_from_msg(msg.header.stamp)
        if after is None or stamp < after:
            return
        self.frames_rejected += 1
        self._last_rejection = (f'the cloud stamped {stamp * 1e-9:.3f} s was rejected '
                                f'({msg.cause}): {msg.message}')
        self.degraded.set('frames', f'{self.frames_rejected} frames rejected by '
                          f'segmentation_node this run; the last: {self._last_rejection}',
                          time.monotonic())
        if self._rejection_latch.report(msg.cause, self.get_clock().now().nanoseconds):
            self.get_logger().warning(f'waiting for a scene: {self._last_rejection} (each '
                                      'cause said at most once per 10 s)')

    def _on_start(self, request, response):
        response.success, response.message = self._start()
        return response

    def _on_stop(self, request, response):
        """Stop after the current action: a running motion goes on to its end."""
        with self._lock:
            if self.state != 'running':
                response.success, response.message = False, f'the cycle is {self.state}'
                return response
            if self._stop.is_set():
                response.success = False
                response.message = 'a stop is already pending: the cycle stops after the '\
                    'current action'
                return response
            self._stop.set()
            action = self._goal_name
        with self._scene_ready:
            self._scene_ready.notify_all()
        response.success = True
        response.message = (
            f'stopping after the current action: the {action} goal runs to its end '
            '(/cell_cycle/stop_now cancels it)' if action else
            'stopping after the current action (no motion is running)')
        return response

    def _on_stop_now(self, request, response):
        """Stop now: cancel the running motion goal; say whether the driver cancelled it."""
        with self._lock:
            if self.state != 'running':
                response.success, response.message = False, f'the cycle is {self.state}'
                return response
            self._stop.set()
            self._stop_now = True
            name = self._goal_name
        with self._scene_ready:
            self._scene_ready.notify_all()
        if not name:
            response.success = True
            response.message = 'stopping now: no motion was running'
            return response
        try:  # cancel all of that action's goals: the goal's handle may not be here yet
            answer = self._wait(self._cancel_clients[name].call_async(CancelGoal.Request()),
                                self.params.service_timeout, f'{name} cancel')
        except TimeoutError as err:
            response.success = False
            response.message = f'asked {name} to cancel its goal: {err}; the motion may go on'
            return response
        response.success = bool(answer.goals_canceling)
        response.message = (
            f'cancelled the running {name} goal; the cycle stops' if response.success else
            f'{name} did not cancel its goal (return code {answer.return_code}: it may have '
            'just ended); the cycle stops after it')
        return response

    def _start(self) -> tuple[bool, str]:
        with self._lock:
            if self.state == 'running':
                return False, 'the cycle is already running'
            if self._capture_error:
                return False, f'cannot capture: {self._capture_error}'
            self.run += 1
            self.counters = CycleCounters()
            self.misses = MissedGrasps()
            self.last = dec.Decision('', f'run {self.run} started')
            self.last_quality = 0.0
            self._fault = None
            self.frames_rejected = self.empty_contradicted = 0
            self._last_rejection = ''
            self.degraded.clear_all()
            self.health = cycle_monitor()
            self.health.start(self.get_clock().now().nanoseconds)
            self.guard.start_run(set(SERVERS.values()),
                                 after_ns=self.get_clock().now().nanoseconds)
            self._stop.clear()
            self._stop_now = False
            self.state = 'running'
            self._publish_status()
            self._worker = threading.Thread(target=self._run, name='cell_cycle', daemon=True)
            self._worker.start()
        return True, f'cycle started (run {self.run})'

    # ------------------------------------------------------------------ the cycle
    def _run(self) -> None:
        reason, fault = 'stopped by /cell_cycle/stop after the current action', None
        motion_end = self.get_clock().now().nanoseconds
        retries = NodeRetries(MAX_NODE_RETRIES)
        try:
            while not self._stop.is_set() and rclpy.ok(context=self.context):
                try:
                    self._hold_for_nodes()
                    scene = self._fresh_scene(motion_end)
                    stamp = stamp_ns_from_msg(scene.header.stamp)
                    self.get_logger().info(
                        f'scene of the cloud stamped {stamp} ns, '
                        f'{(stamp - motion_end) * 1e-9:.3f} s after the last motion ended '
                        f'({motion_end} ns)')
                    if not scene.objects:
                        scene, confirmed = self._confirm_empty(scene)
                        if confirmed:
                            reason = confirmed
                            break
                    why = stop_reason(self.counters, len(scene.objects),
                                      self.params.max_actions,
                                      self.params.max_consecutive_failures)
                    if why is not None:
                        reason = why
                        break
                    self._step(scene)
                    retries.succeeded()
                except (StopRequested, NothingToDo):
                    raise
                except NodeTrouble as trouble:
                    self._interrupted(str(trouble))
                    self.get_logger().warning(str(trouble))
                    if trouble.fatal:
                        raise
                    retries.failed(trouble)
                    self.degraded.set('retry', f'retrying with a fresh scene: {trouble}',
                                      time.monotonic())
                    self.degraded.clear('retry', time.monotonic())
                except Exception as err:  # noqa: B902 - counted here, reported below
                    self._interrupted(str(err) if isinstance(err, StepError) else repr(err))
                    raise
                finally:
                    self._action = None
                motion_end = self.get_clock().now().nanoseconds
                self._publish_status()
        except StopRequested:
            pass
        except NothingToDo as done:
            reason = str(done)
        except StepError as err:
            fault, reason = str(err), f'stopped: {err}'
            self._failed(reason)
        except Exception as err:  # noqa: B902 - the node must survive; the log says why
            fault = f'an unexpected error: {err!r}'
            reason = f'stopped by {fault}'
            self._failed(reason)
        if self._stop_now and fault is None and reason.startswith('stopped by'):
            reason = 'stopped now by /cell_cycle/stop_now'
        c = self.counters
        # Logged before the final status goes out: whoever sees 'stopped' finds the log.
        line = (f'cycle ended ({reason}): {c.picks} picks, {c.pushes} pushes, {c.failures} '
                f'failures, {c.actions} actions, {c.picks_per_action:.3f} picks per action')
        if fault:  # rclpy refuses one call site logging at two severities
            self.get_logger().error(line)
        else:
            self.get_logger().info(line)
        with self._lock:
            self.last = dec.Decision('stop', reason)
            self._fault = fault
            self.state = 'stopped'
            self._publish_status()

    def _interrupted(self, message: str) -> None:
        """Count the action a lost or restarted node interrupted (none is lost from the
        counts): a grasp or a push whose goal or plan was lost failed; a push executed
        before its after-scene was lost is an executed push whose motion is unknown."""
        action = self._action
        if action is None:
            return
        if action == 'grasp':
            self.counters.record_grasp(False)
        elif action == 'push':
            self.counters.record_push(False)
        elif action == 'pushed':
            self.counters.record_push(True)
        kind = {'pushed': 'push'}.get(action, action)
        self.last = dec.Decision(kind, f'{kind} interrupted: {message}')
        self._failed(f'{kind} interrupted: {message}')

    def _confirm_empty(self, first) -> tuple:
        """(scene, reason): an empty scene ends the cycle only when a second, independent
        capture (a cloud taken after the first) is empty too; else the second scene."""
        t1 = stamp_ns_from_msg(first.header.stamp)
        self.get_logger().info(f'empty scene of the cloud stamped {t1 * 1e-9:.3f} s: '
                               'capturing again to confirm the bin is clear')
        second = self._fresh_scene(t1 + 1)
        t2 = stamp_ns_from_msg(second.header.stamp)
        if not second.objects:
            return second, (f'bin clear: seen empty in two captures (clouds stamped '
                            f'{t1 * 1e-9:.3f} s and {t2 * 1e-9:.3f} s)')
        self.empty_contradicted += 1
        message = (f'the empty scene of the cloud stamped {t1 * 1e-9:.3f} s was not '
                   f'confirmed: the next capture ({t2 * 1e-9:.3f} s) shows '
                   f'{len(second.objects)} objects; not bin clear, going on')
        self.get_logger().warning(message)
        now = time.monotonic()
        self.degraded.set('empty', message, now)
        self.degraded.clear('empty', now)
        return second, None

    def _step(self, scene) -> None:
        """One :func:`push_cell.step.cycle_step` with this node as its IO; log it."""
        step = cycle_step(self, scene, self.params, self.counters, self.misses)
        self.last, self.last_quality = step.decision, step.quality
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
    def evaluate(self, scene, include_zero_quality: bool = False) -> Evaluation:
        """/evaluate_grasps on ``scene``; StepError when refused."""
        quality = self._call(self.evaluate_client, EvaluateGrasps.Request(
            scene=scene, grasps_per_object=self.params.grasps_per_object,
            include_zero_quality=bool(include_zero_quality)), '/evaluate_grasps')
        if not quality.success:
            raise StepError(f'/evaluate_grasps refused the scene: {quality.message}')
        qualities = tuple(g.quality for g in quality.best_grasps)
        if not all(math.isfinite(v) for v in (quality.overall_quality,) + qualities):
            raise StepError(f'/evaluate_grasps answered a non-finite quality (overall '
                            f'{quality.overall_quality}, grasps {list(qualities)}): not a '
                            'rating the cycle can decide on')
        self.last_quality = clip_quality(quality.overall_quality)
        return Evaluation(float(quality.overall_quality), tuple(quality.best_grasps),
                          qualities)

    def plan(self, scene, policy: str) -> PlanAnswer:
        """/plan_push of ``policy`` on ``scene`` (a plan lost with its node: a failed push)."""
        self._action = 'push'
        plan = self._call(self.plan_client, PlanPush.Request(policy=policy, scene=scene),
                          '/plan_push')
        self._action = None  # planned: the decision may still be to grasp
        if plan.success and math.isnan(plan.push.score):  # inf is a score (a ratio)
            raise StepError(f'/plan_push answered a push of score NaN ({plan.message})')
        return PlanAnswer(bool(plan.success), plan.push if plan.success else None,
                          float(plan.push.score), plan.message)

    def grasp(self, grasp) -> tuple[bool, str]:
        """/execute_grasp; counted on /diagnostics."""
        if self._stop.is_set():
            raise StopRequested()  # stop after the current action: none is started
        start = time.perf_counter()
        self._action = 'grasp'
        ok, message = self._execute(self.grasp_action, ExecuteGrasp.Goal(grasp=grasp),
                                    '/execute_grasp')
        self._action = None  # counted by the step
        self.health.processed(time.perf_counter() - start, self.get_clock().now().nanoseconds,
                              '' if ok else f'grasp missed: {message}')
        return ok, message

    def push(self, push) -> tuple[bool, str]:
        """/execute_push; counted on /diagnostics."""
        if self._stop.is_set():
            raise StopRequested()
        start = time.perf_counter()
        self._action = 'push'
        ok, message = self._execute(self.push_action, ExecutePush.Goal(push=push),
                                    '/execute_push')
        self._action = 'pushed' if ok else None  # counted by the step
        self.health.processed(time.perf_counter() - start, self.get_clock().now().nanoseconds,
                              '' if ok else f'push failed: {message}')
        return ok, message

    def scene_after_push(self):
        """The first scene captured after the push ended (part of the push: a stop
        requested meanwhile waits for it)."""
        return self._fresh_scene(self.get_clock().now().nanoseconds, stoppable=False)

    @staticmethod
    def centroids(scene) -> list:
        return centroids(scene)

    @staticmethod
    def object_centroids(scene) -> list:
        return object_centroids(scene)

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
                                  min(SCENE_STALE_AFTER, self.params.scene_timeout),
                                  self.degraded.messages(time.monotonic()), self._fault)
            self.diagnostics_pub.publish(diagnostic_array_from_report(
                status, f'{self.get_name()}: /perception/objects', 'cell', now.to_msg()))
        except Exception as err:  # noqa: B902 - diagnostics must not end the process
            self.get_logger().error(f'/diagnostics failed: {err!r}')

    def _publish_status(self) -> None:
        c = self.counters
        msg = CycleStatus(state=self.state, actions=c.actions, picks=c.picks,
                          grasp_failures=c.grasp_failures, pushes=c.pushes,
                          pushes_without_motion=c.pushes_without_motion,
                          pushes_without_contact=c.pushes_without_contact, failures=c.failures,
                          consecutive_failures=c.consecutive_failures,
                          last_decision=self.last.action, last_reason=self.last.reason,
                          last_quality=float(self.last_quality), run=self.run,
                          frames_rejected=self.frames_rejected,
                          empty_scenes_contradicted=self.empty_contradicted,
                          degraded='; '.join(self.degraded.messages(time.monotonic())))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


def main(args=None) -> int:
    # Three threads: a stop_now waiting for the cancel answer never holds up the rest.
    return run_node(CellCycleNode, args, name='cell_cycle_node', num_threads=3,
                    on_shutdown=lambda node: node._stop.set())


if __name__ == '__main__':
    sys.exit(main())
