"""What driver_node's two node classes share (see :mod:`yumi_driver_sim.driver_node`).

The mode-independent parameters and the cell layout, the /execute_push and
/execute_grasp action servers (one motion at a time, push or grasp; the push's frame
check; bad goals answered with ``success=false``) and the runtime parameter policy.
"""

from dataclasses import fields
import threading

from push_core.params import declare_from_defaults, replace_known
from push_interfaces.action import ExecuteGrasp, ExecutePush
import pybullet
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from yumi_driver_sim import conversions
from yumi_driver_sim.cell_layout import CellLayout, layout_from_dict
from yumi_driver_sim.driver_params import (check_driver_params, DRIVER_PARAM_NAMES,
                                           DriverParams, runtime_change_error)
from yumi_driver_sim.push_motion import PushRefused

NODE_NAME = 'driver_node'
LAYOUT_PARAM_NAMES = tuple(f.name for f in fields(CellLayout))


class DriverNodeBase(Node):
    """The mode-independent shell; subclasses implement :meth:`run_push`."""

    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        defaults = DriverParams()
        self.common = check_driver_params(replace_known(
            defaults, declare_from_defaults(self, defaults, DRIVER_PARAM_NAMES),
            DRIVER_PARAM_NAMES))
        self.mode = self.common.mode
        self.bin_frame = self.common.bin_frame
        self.layout = layout_from_dict(
            declare_from_defaults(self, CellLayout(), LAYOUT_PARAM_NAMES))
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

    def watch_parameters(self) -> None:
        """Validate runtime changes from now on (after the subclass declared its own)."""
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------ parameters
    def _on_set_parameters(self, changes) -> SetParametersResult:
        """Only the mode's runtime parameters may change; each change is validated."""
        reason = runtime_change_error([p.name for p in changes], self.mode)
        if not reason:
            try:
                self.apply_runtime_params({p.name: p.value for p in changes
                                           if p.name != 'use_sim_time'})
            except (ValueError, TypeError) as err:
                reason = str(err)
        return SetParametersResult(successful=not reason, reason=reason)

    def apply_runtime_params(self, values: dict) -> None:
        """Validate and apply runtime changes (raise ValueError to refuse them)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- action
    def _on_goal(self, _goal):
        """One motion at a time: a push or grasp arriving while another runs is rejected."""
        with self._busy_lock:
            if self._busy:
                self.get_logger().warning('goal rejected: another motion is executing')
                return GoalResponse.REJECT
            self._busy = True
            return GoalResponse.ACCEPT

    def _execute(self, goal_handle):
        try:
            return self._execute_goal(goal_handle)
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
        try:
            result = ExecuteGrasp.Result()
            kind, position, quat, width = conversions.grasp_from_msg(goal_handle.request.grasp)
            try:
                result.success, result.message = self.run_grasp(goal_handle, kind, position,
                                                                quat, width)
            except (ValueError, pybullet.error) as exc:
                result.success, result.message = False, f'grasp refused: {exc}'
            return self._end_goal(goal_handle, result)
        finally:
            with self._busy_lock:
                self._busy = False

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
