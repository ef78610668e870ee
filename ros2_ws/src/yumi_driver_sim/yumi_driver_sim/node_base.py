"""What driver_node's two node classes share (see :mod:`yumi_driver_sim.driver_node`).

The mode-independent parameters and the cell layout, the /execute_push and
/execute_grasp action servers (one motion at a time, push or grasp; the push's frame
check; bad goals answered with ``success=false``), the runtime parameter policy and
``/diagnostics`` (about 1 Hz, one ``DiagnosticStatus`` named ``driver_node: <input>``
from a :class:`push_core.health.HealthMonitor`): every goal is counted as processed or
refused (its refusal or failure message is the last refusal, WARN for 10 s), its
duration (the motion's) is the last processing time; an unexpected exception in a goal
is ERROR. The input depends on the mode: ``/joint_states`` in real mode (fed by
:class:`~yumi_driver_sim.real_node.RealDriverNode`), the goals in sim mode.

A lifecycle node (rclpy.lifecycle): parameters are read and checked, interfaces created,
when the node is built; motion goals are accepted only in the ACTIVE state. ``autostart``
(default true) configures and activates it at start; deactivating it rejects new goals
and holds a running real motion.
"""

from dataclasses import fields, replace
import threading
import time
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from push_core.health import HealthMonitor, HealthReport

from push_core.params import declare_from_defaults, replace_known
from push_interfaces.action import ExecuteGrasp, ExecutePush
from push_ros.conversions import diagnostic_array_from_report
import pybullet
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from yumi_driver_sim import conversions
from yumi_driver_sim.driver_params import (check_driver_params, check_place_param,
                                           DRIVER_PARAM_NAMES, DriverParams,
                                           runtime_change_error, sim_time_error)
from yumi_motion.cell_layout import CellLayout, layout_from_dict
from yumi_motion.push_motion import PushRefused

NODE_NAME = 'driver_node'
LAYOUT_PARAM_NAMES = tuple(f.name for f in fields(CellLayout))
DIAGNOSTICS_PERIOD = 1.0  # s between /diagnostics messages


class DriverNodeBase(LifecycleNode):
    """The mode-independent shell; subclasses implement :meth:`run_push`."""

    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        self.active = False
        defaults = DriverParams()
        self.common = check_driver_params(replace_known(
            defaults, declare_from_defaults(self, defaults, DRIVER_PARAM_NAMES),
            DRIVER_PARAM_NAMES))
        self.mode = self.common.mode
        self.bin_frame = self.common.bin_frame
        self.layout = layout_from_dict(
            declare_from_defaults(self, CellLayout(), LAYOUT_PARAM_NAMES))
        # Checked against the layout here: a bad place_pose stops the node at start.
        self.common = replace(self.common, place_pose=self.checked_place(
            self.common.place_pose))
        self._busy_lock = threading.Lock()
        self._busy = False
        self.action = ActionServer(
            self, ExecutePush, '/execute_push', self._execute,
            callback_group=ReentrantCallbackGroup(), goal_callback=self._on_goal,
            cancel_callback=lambda _: CancelResponse.ACCEPT)
        self.grasp_action = ActionServer(
            self, ExecuteGrasp, '/execute_grasp', self._execute_grasp,
            callback_group=ReentrantCallbackGroup(), goal_callback=self._on_goal,
            cancel_callback=lambda _: CancelResponse.ACCEPT)
        self.health: Optional[HealthMonitor] = None
        self._diag_input = ''

    def start_diagnostics(self, health: HealthMonitor, input_name: str) -> None:
        """Publish ``health`` on /diagnostics at about 1 Hz from now on, as
        ``driver_node: <input_name>``. The timer has its own callback group (it never
        waits behind a goal or the joint state monitor) and only formats the report."""
        self.health = health
        self._diag_input = input_name
        health.start(self._now_ns())
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics,
                          callback_group=MutuallyExclusiveCallbackGroup())

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _publish_diagnostics(self) -> None:
        try:
            now = self.get_clock().now()
            report = self.health.report(now.nanoseconds)
            report = HealthReport(report.level, report.message,
                                  report.values + self.extra_diagnostics())
            self.diagnostics_pub.publish(diagnostic_array_from_report(
                report, f'{self.get_name()}: {self._diag_input}', f'yumi ({self.mode})',
                now.to_msg()))
        except Exception as err:  # noqa: B902 - diagnostics must not end the process
            self.get_logger().error(f'/diagnostics failed: {err!r}')

    # ------------------------------------------------------------- lifecycle
    def on_configure(self, state) -> TransitionCallbackReturn:
        self.get_logger().info('configured (parameters were checked at start-up)')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.active = True
        self.get_logger().info('active: motion goals are accepted')
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.active = False
        self.get_logger().info('inactive: motion goals are rejected')
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self.active = False
        return TransitionCallbackReturn.SUCCESS

    def goal_arrived(self) -> None:
        """A goal was accepted (sim mode counts goals as its input)."""

    def extra_diagnostics(self) -> tuple:
        """More (key, value) pairs for /diagnostics (sim mode: its ``world``)."""
        return ()

    def watch_parameters(self) -> None:
        """Validate runtime changes from now on (after the subclass declared its own)."""
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------ parameters
    def _on_set_parameters(self, changes) -> SetParametersResult:
        """Only the mode's runtime parameters may change; each change is validated."""
        sim_time = [sim_time_error(self.mode, p.value) for p in changes
                    if p.name == 'use_sim_time']
        reason = (runtime_change_error([p.name for p in changes], self.mode)
                  or next((e for e in sim_time if e), ''))
        if not reason:
            try:
                values = {p.name: p.value for p in changes if p.name != 'use_sim_time'}
                place = (self.checked_place(values.pop('place_pose'))
                         if 'place_pose' in values else None)
                self.apply_runtime_params(values)
                if place is not None:   # applies to the next grasp
                    self.common = replace(self.common, place_pose=place)
            except (ValueError, TypeError) as err:
                reason = str(err)
        return SetParametersResult(successful=not reason, reason=reason)

    def checked_place(self, pose) -> tuple:
        """``place_pose`` checked against the layout (a mode may check more); raises
        ValueError naming the problem."""
        return check_place_param(pose, self.layout)

    def apply_runtime_params(self, values: dict) -> None:
        """Validate and apply runtime changes (raise ValueError to refuse them)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- action
    def _on_goal(self, _goal):
        """One motion at a time: a push or grasp arriving while another runs is rejected."""
        with self._busy_lock:
            reason = ''
            if not self.active:
                reason = (f'goal rejected: {NODE_NAME} is not active (ros2 lifecycle set '
                          f'/{NODE_NAME} activate)')
            elif self._busy:
                reason = 'goal rejected: another motion is executing'
            if reason:
                self.get_logger().warning(reason)
                if self.health is not None:
                    self.health.processed(0.0, self._now_ns(), reason)
                return GoalResponse.REJECT
            self._busy = True
            return GoalResponse.ACCEPT

    def _execute(self, goal_handle):
        return self._run_goal(self._execute_goal, goal_handle)

    def _run_goal(self, execute, goal_handle):
        """Run one accepted goal, free the driver for the next and tell the monitor."""
        start = time.perf_counter()
        try:
            self.goal_arrived()
            result = execute(goal_handle)
            if self.health is not None:
                self.health.processed(time.perf_counter() - start, self._now_ns(),
                                      '' if result.success else result.message)
            return result
        except Exception as err:  # noqa: B902 - reported, then rclpy aborts the goal
            if self.health is not None:
                self.health.failed(repr(err), self._now_ns())
            raise
        finally:
            with self._busy_lock:
                self._busy = False

    def _execute_goal(self, goal_handle):
        result = ExecutePush.Result()
        frame, start, end = conversions.push_from_msg(goal_handle.request.push)
        try:
            if frame not in ('', self.bin_frame):
                raise PushRefused(f"expected the push in frame '{self.bin_frame}', got "
                                  f"'{frame}'")
            result.success, result.message = self.run_push(goal_handle, start, end)
        except (ValueError, pybullet.error) as exc:
            # Bad goals (and a simulator error on one goal) end that goal, not the node.
            result.success, result.message = False, f'push refused: {exc}'
        return self._end_goal(goal_handle, result)

    def _end_goal(self, goal_handle, result):
        if not result.success:
            self.get_logger().warning(result.message)
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _execute_grasp(self, goal_handle):
        return self._run_goal(self._execute_grasp_goal, goal_handle)

    def _execute_grasp_goal(self, goal_handle):
        result = ExecuteGrasp.Result()
        kind, position, quat, width = conversions.grasp_from_msg(goal_handle.request.grasp)
        try:
            result.success, result.message = self.run_grasp(goal_handle, kind, position,
                                                            quat, width)
        except (ValueError, pybullet.error) as exc:
            result.success, result.message = False, f'grasp refused: {exc}'
        return self._end_goal(goal_handle, result)

    def run_push(self, goal_handle, start, end) -> tuple[bool, str]:
        """Execute one checked-frame push; (success, message)."""
        raise NotImplementedError

    def run_grasp(self, goal_handle, kind, position, quat, width) -> tuple[bool, str]:
        """Execute one grasp (bin frame); (success, message)."""
        raise NotImplementedError

    def publish_grasp_feedback(self, goal_handle, progress: float, phase: str) -> None:
        goal_handle.publish_feedback(ExecuteGrasp.Feedback(progress=float(progress),
                                                           phase=str(phase)))

    def publish_feedback(self, goal_handle, progress: float, tcp) -> None:
        goal_handle.publish_feedback(ExecutePush.Feedback(
            progress=float(progress), tcp=conversions.point_msg(tcp)))
