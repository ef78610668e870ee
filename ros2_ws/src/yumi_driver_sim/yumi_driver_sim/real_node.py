"""driver_node ``mode:=real``: a thin shell over :class:`.real_executor.RealExecutor`.

A push is planned from fresh ``/joint_states`` and sent as one JointTrajectory naming
every controller joint (``controller_joints``, default abb_ros2's 14 YuMi joints) on
``trajectory_topic``, or with ``use_action`` as a control_msgs FollowJointTrajectory
goal to ``action_name``. A timer at ``monitor_rate`` follows ``/joint_states`` with a
:class:`~yumi_driver_sim.tracking.TrajectoryTracker`: the push succeeds only when the
moving arm arrived; stale joint states, a tracking error above ``path_tolerance``,
no arrival by the deadline, a failed action result, or a cancel send a hold (every
joint where it is) and end the goal with ``success=false`` naming the joint and the
reason. With ``dry_run`` (the default) the trajectory is only logged.
"""

from dataclasses import dataclass
import importlib
import threading
import time
from typing import Callable, Optional

from push_core.health import HealthMonitor
from push_core.params import declare_from_defaults
import pybullet
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from yumi_driver_sim import conversions
from yumi_driver_sim.driver_params import (default_controller_joints, REAL_PARAM_NAMES,
                                           real_params_from_values, RealParams,
                                           sim_time_error)
from yumi_driver_sim.node_base import DriverNodeBase
from yumi_driver_sim.real_executor import ASSUMPTIONS, RealExecutor
from yumi_driver_sim.robot_state import RobotStateMonitor
from yumi_driver_sim.smart_gripper import (gripper_steps, GripperUnavailable, INIT_STEPS,
                                           jaw_verdict, poll, release_steps,
                                           RwsSmartGripper)
from yumi_driver_sim.tracking import (ARRIVED, FAULT, goal_tolerances, JointStateBuffer,
                                      outcome_from_action_result, TrajectoryTracker)
from yumi_driver_sim.trajectory import ControllerTrajectory
from yumi_motion.push_motion import PushRefused
from yumi_motion.yumi import default_cache_dir, YumiKinematics

#: Feedback every this many monitor ticks.
FEEDBACK_EVERY = 5
#: Seconds the execute callback waits beyond the tracker's deadline before it ends the
#: goal itself (only if the monitor timer stopped running).
WATCHDOG_MARGIN = 2.0
#: Least seconds without /joint_states before /diagnostics says STALE.
JOINT_STATES_STALE_AFTER = 2.0


@dataclass
class _Run:
    """One trajectory being followed (shared by the execute callback and the monitor)."""

    goal_handle: object
    trajectory: ControllerTrajectory
    on_progress: Callable
    tracker: TrajectoryTracker
    done: threading.Event
    outcome: Optional[tuple] = None
    action_outcome: Optional[tuple] = None
    action_handle: object = None
    ticks: int = 0


def diagnostics_stale_after(p: RealParams) -> float:
    """Seconds without /joint_states after which /diagnostics says STALE: the
    controller's silence a motion would refuse (``joint_state_timeout``), but at least
    :data:`JOINT_STATES_STALE_AFTER` so that a 1 Hz report does not flicker on one late
    message."""
    return max(JOINT_STATES_STALE_AFTER, float(p.joint_state_timeout))


class RealDriverNode(DriverNodeBase):
    """The real YuMi's driver (see the module docstring)."""

    def __init__(self, **node_kwargs):
        super().__init__(**node_kwargs)
        reason = sim_time_error(self.mode, self.get_parameter('use_sim_time').value)
        if reason:
            raise ValueError(reason)
        self.params = self._declare_real_params()
        p = self.params
        self._kin_client = pybullet.connect(pybullet.DIRECT)
        kin = YumiKinematics(self._kin_client, (0, 0, 0, 0, 0, 0, 1),
                             self.common.cache_dir or default_cache_dir(),
                             world_T_bin=self.layout.base_T_bin())
        self.real = RealExecutor(kin, self.layout, p)
        self.states = JointStateBuffer()
        # Receipt time of the latest /joint_states message, notified to run_push.
        self._state_received = threading.Condition()
        self._last_receipt = float('-inf')
        self._run: Optional[_Run] = None
        self._run_lock = threading.Lock()
        monitor = MutuallyExclusiveCallbackGroup()
        self.traj_pub = self.create_publisher(JointTrajectory, p.trajectory_topic, 10)
        self.create_subscription(JointState, p.joint_states_topic, self._on_joint_states, 10,
                                 callback_group=monitor)
        self.create_timer(1.0 / p.monitor_rate, self._tick, callback_group=monitor)
        self._follow_type, self._joint_tolerance = None, None
        self._action_error, self._action_client = '', None
        if p.use_action:
            self._init_action(MutuallyExclusiveCallbackGroup())
        self.robot_state, self._robot_state_error = None, ''
        if p.robot_state_check:
            self._init_robot_state(monitor)
        self._gripper, self._gripper_error = None, ''
        self._gripper_initialised = False
        self._init_gripper()
        self.watch_parameters()
        self.start_diagnostics(HealthMonitor('joint state', diagnostics_stale_after(p),
                                             stale_from='arrival'), p.joint_states_topic)
        self._log_assumptions()

    def _declare_real_params(self) -> RealParams:
        defaults = RealParams()
        names = [n for n in REAL_PARAM_NAMES if n != 'controller_joints']
        values = declare_from_defaults(self, defaults, names)
        # The default joint list depends on joint_prefix, so it is declared after it.
        values['controller_joints'] = self.declare_parameter(
            'controller_joints', list(default_controller_joints(values['joint_prefix']))).value
        return real_params_from_values(values, defaults)

    def _init_action(self, group) -> None:
        """control_msgs is imported only here: it is on the cell (apt), not on PyPI."""
        try:
            module = importlib.import_module('control_msgs.action')
            self._joint_tolerance = importlib.import_module('control_msgs.msg').JointTolerance
        except ImportError:
            self._action_error = ('use_action:=true needs control_msgs (apt install '
                                  'ros-jazzy-control-msgs), which is not importable here; '
                                  'every push is refused (use_action:=false sends on '
                                  f'{self.params.trajectory_topic})')
            self.get_logger().error(self._action_error)
            return
        self._follow_type = module.FollowJointTrajectory
        self._action_client = ActionClient(self, self._follow_type, self.params.action_name,
                                           callback_group=group)

    def _init_robot_state(self, group) -> None:
        """Follow abb_rws_client's state topics (abb_ros2_msgs, imported only here)."""
        p = self.params
        ns = p.rws_namespace.rstrip('/')
        names = (f'{ns}/system_states', f'{ns}/sm_addin/runtime_states')
        try:
            system_type = importlib.import_module('abb_robot_msgs.msg').SystemState
            runtime_type = importlib.import_module('abb_rapid_sm_addin_msgs.msg').RuntimeState
        except ImportError as exc:
            self._robot_state_error = (
                'robot_state_check:=true needs abb_robot_msgs and abb_rapid_sm_addin_msgs '
                f'(abb_ros2_msgs, cell.repos), which are not importable here ({exc}); every '
                'live motion is refused')
            self.get_logger().error(self._robot_state_error)
            return
        self.robot_state = RobotStateMonitor((p.sg_task_left, p.sg_task_right),
                                             p.robot_state_timeout, names)
        self.create_subscription(system_type, names[0], self._on_system_state, 10,
                                 callback_group=group)
        self.create_subscription(runtime_type, names[1], self._on_runtime_state, 10,
                                 callback_group=group)

    def _on_system_state(self, msg) -> None:
        self.robot_state.update_system(self._now(), msg.motors_on, msg.auto_mode,
                                       msg.rapid_running)

    def _on_runtime_state(self, msg) -> None:
        self.robot_state.update_runtime(self._now(), [
            (m.rapid_task, m.sm_state, m.egm_action) for m in msg.state_machines])

    def robot_not_ready(self) -> str:
        """'' if the robot may move (or the check is off), else why not."""
        if not self.params.robot_state_check:
            return ''
        if self.robot_state is None:
            return self._robot_state_error
        return self.robot_state.not_ready(self._now())

    def _init_gripper(self) -> None:
        """The SmartGripper interface (abb_ros2's RWS client), imported only if asked for."""
        p = self.params
        if p.gripper == 'none':
            self._gripper_error = ('no gripper interface (gripper:=none): a grasp needs the '
                                   'SmartGripper, gripper:=rws_smart_gripper')
            return
        try:
            self._gripper = RwsSmartGripper(self, p.rws_namespace,
                                            MutuallyExclusiveCallbackGroup())
        except GripperUnavailable as exc:
            self._gripper_error = str(exc)
            self.get_logger().error(f'{exc}; every grasp with dry_run:=false is refused')

    def _log_assumptions(self) -> None:
        p = self.params
        via = f'action {p.action_name}' if p.use_action else f'topic {p.trajectory_topic}'
        self.get_logger().info(
            f"driver_node up in real mode ({'dry_run: nothing is sent' if p.dry_run else 'LIVE'}"
            f'): trajectories of {len(self.real.joint_names)} joints '
            f'{list(self.real.joint_names)} on {via}; arrival on {p.joint_states_topic} '
            f'(goal_tolerance {p.goal_tolerance} rad, path_tolerance {p.path_tolerance} rad, '
            f'goal_time_slack {p.goal_time_slack} s, joint_state_timeout '
            f'{p.joint_state_timeout} s). Assumes: ' + '; '.join(ASSUMPTIONS))

    def apply_runtime_params(self, values: dict) -> None:
        self.params = real_params_from_values(values, self.params)
        self.real.params = self.params
        self.health.stale_after = diagnostics_stale_after(self.params)

    # ----------------------------------------------------------- callbacks
    def _now(self) -> float:
        """ROS time in seconds: the clock of joint state stamps and trajectory starts."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_joint_states(self, msg: JointState) -> None:
        now_ns = self._now_ns()
        now = now_ns * 1e-9
        self.health.input(int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec),
                          now_ns)
        self.states.update(msg.name, msg.position, now,
                           conversions.seconds_from_stamp(msg.header.stamp))
        with self._state_received:
            self._last_receipt = now
            self._state_received.notify_all()

    def _check_fresh_after(self, since: float) -> None:
        """Fresh joint states received after ``since`` (planning's end), or PushRefused.

        Planning holds the GIL for a few tenths of a second (pybullet), so the
        subscription may not have run meanwhile: the states checked before planning
        may be older than ``joint_state_timeout`` by now although the controller kept
        publishing. Wait up to ``joint_state_timeout`` for a message received after
        planning, then check every joint again, so a trajectory is sent only from
        states fresh at the send time and the first monitor tick does not judge the
        driver's own backlog as the controller's silence.
        """
        p = self.params
        with self._state_received:
            self._state_received.wait_for(lambda: self._last_receipt > since,
                                          p.joint_state_timeout)
        try:
            self.states.check_fresh(self.real.joint_names, self._now(), p.joint_state_timeout,
                                    p.joint_states_topic)
        except ValueError as exc:
            raise PushRefused(f'after planning: {exc}') from None

    def run_push(self, goal_handle, start, end) -> tuple[bool, str]:
        p = self.params
        if self._action_error:
            raise PushRefused(self._action_error)
        prepared = self.real.prepare(start, end, self.states, self._now())
        summary = f'{prepared.summary} on {self._where()}'
        if p.dry_run or not p.wait_for_execution:
            # Nothing to follow in time: report the planned path at once.
            for progress, tcp in self.real.planned_feedback(prepared):
                self.publish_feedback(goal_handle, progress, tcp)
        if p.dry_run:
            self.get_logger().info(f'dry_run: trajectory NOT sent ({summary})')
            return True, f'dry_run: trajectory logged, nothing sent ({summary})'

        def on_progress(elapsed, positions):
            fb = self.real.feedback(prepared, elapsed, positions)
            if fb is not None:
                self.publish_feedback(goal_handle, *fb)
        ok, message = self._send_and_follow(goal_handle, prepared.trajectory, on_progress)
        if not p.wait_for_execution:  # sent: the arm may well be moving, nothing failed
            return False, f'push sent, not confirmed ({summary}): {message}'
        return ok, (f'trajectory executed ({summary}): {message}' if ok
                    else f'push failed ({summary}): {message}')

    def run_grasp(self, goal_handle, kind, position, quat, width) -> tuple[bool, str]:
        """Plan, then (live) open, approach, close, lift, place, release, return; see the
        package README.

        A dry run plans and checks every trajectory and answers success=false: nothing
        was picked. Live, success means every step was executed and arrived; the driver
        does not sense whether the object is held.
        """
        p = self.params
        if self._action_error:
            raise PushRefused(self._action_error)
        place_pose = self.common.place_pose
        prepared = self.real.prepare_grasp(kind, position, quat, width, self.states,
                                           self._now(), place_pose=place_pose)
        summary = f'{prepared.summary} on {self._where()}'
        place_at = f'place_pose {[round(v, 4) for v in place_pose[:3]]} m (bin frame)'
        gripper_steps(kind, width, p.sg_target_is_gap)   # a width the jaws cannot take
        if p.dry_run:
            total = prepared.duration()
            t = 0.0
            for phase, traj in (('lift', prepared.lift), ('place', prepared.place),
                                ('release', None), ('return', prepared.ret)):
                t += traj.duration if traj is not None else 0.0
                self.publish_grasp_feedback(goal_handle, t / total, phase)
            self.get_logger().info(f'dry_run: grasp trajectories NOT sent ({summary}), '
                                   f'would place at {place_at}')
            return False, (f'dry_run: grasp planned and checked, nothing sent, nothing '
                           f'picked, would place at {place_at} ({summary})')
        if self._gripper is None:
            raise PushRefused(self._gripper_error)
        if not p.wait_for_execution:
            raise PushRefused('a grasp needs wait_for_execution:=true (the gripper closes '
                              'only after the approach arrived)')
        reason = self.robot_not_ready()
        if reason:
            raise PushRefused(f'robot not ready: {reason}')
        ok, message = self._ensure_gripper_initialised()
        if not ok:
            return False, f'grasp failed initialising the grippers ({summary}): {message}'
        task = p.sg_task_left if prepared.plan.arm == 'left' else p.sg_task_right
        open_steps, close_steps = gripper_steps(kind, width, p.sg_target_is_gap)
        total = prepared.duration()
        elapsed = [0.0]   # seconds of the trajectories already followed

        def follow(traj, phase):
            """Send and follow ``traj`` (a ControllerTrajectory or a callable giving
            one). After the approach a refusal (limits from here, robot not ready, stale
            states) is that phase's failure, not 'grasp refused': the arm has moved."""
            t0 = elapsed[0]
            if goal_handle.is_cancel_requested:   # nothing more is sent once canceled
                return False, f'canceled before the {phase}'
            try:
                traj = traj() if callable(traj) else traj

                def on_progress(t, _positions):
                    self.publish_grasp_feedback(
                        goal_handle, min(1.0, (t0 + min(t, traj.duration)) / total), phase)
                self.publish_grasp_feedback(goal_handle, t0 / total, phase)
                result = self._send_and_follow(goal_handle, traj, on_progress)
            except ValueError as exc:
                if phase == 'approach':
                    raise
                return False, f'the {phase} was refused ({exc})'
            elapsed[0] += traj.duration
            return result

        def from_here(which):
            """The next path from where the arm is now (the other arm held)."""
            return lambda: self.real.path_from(prepared.plan, which,
                                               self.states.positions(self.real.joint_names))

        ok, message = self._gripper.run(task, open_steps, p.gripper_timeout)
        if ok:
            ok, message = (self._verify_jaws(task, open_steps[-1][1]) if open_steps else
                           (True, 'vacuum unverified: RWS reports only that VACUUM_ON_1 ran'))
        if not ok:
            return False, f'grasp failed opening the gripper ({summary}): {message}'
        verified = message
        ok, message = follow(prepared.approach, 'approach')
        if not ok:
            return False, f'grasp failed during the approach ({summary}): {message}'
        if goal_handle.is_cancel_requested:
            return False, f'grasp canceled at the grasp pose, gripper not closed ({summary})'
        phase = 'close' if kind == 'parallel_jaw' else 'seal'
        self.publish_grasp_feedback(goal_handle, elapsed[0] / total, phase)
        ok, message = self._gripper.run(task, close_steps, p.gripper_timeout)
        if not ok:
            return False, (f'grasp failed closing the gripper ({summary}): {message}; the '
                           'arm stays at the grasp pose')
        time.sleep(p.gripper_time)   # the fingers close / the cup seals
        ok, message = follow(from_here('lift'), 'lift')
        if not ok:
            return False, f'grasp failed during the lift ({summary}): {message}'
        ok, message = follow(from_here('place'), 'place')
        if not ok:
            return False, (f'grasp failed during the place ({summary}): {message}; the '
                           'object is still held')
        self.publish_grasp_feedback(goal_handle, elapsed[0] / total, 'release')
        steps = release_steps(kind, width, p.sg_target_is_gap)
        ok, message = self._gripper.run(task, steps, p.gripper_timeout)
        if ok:
            ok, message = (self._verify_jaws(task, steps[-1][1]) if kind == 'parallel_jaw'
                           else (True, 'vacuum off unverified'))
        if not ok:
            return False, (f'grasp failed releasing at {place_at} ({summary}): {message}; '
                           'the arm stays at the place pose')
        time.sleep(p.gripper_time)   # the fingers open / the vacuum decays
        ok, message = follow(from_here('return'), 'return')
        if not ok:
            return False, (f'grasp failed during the return ({summary}): {message}; the '
                           f'object was released at {place_at}')
        return True, (f'grasp executed ({summary}): approach arrived, gripper closed, lift '
                      f'arrived, placed at {place_at}, released, returned home; whether '
                      f'the object is held is not sensed by this driver; {verified}')

    def _ensure_gripper_initialised(self) -> tuple[bool, str]:
        """INITIALIZE + CALIBRATE both SmartGrippers once, before the first live grasp."""
        p = self.params
        if self._gripper_initialised or not p.gripper_init_on_start:
            return True, 'initialised'
        for task in (p.sg_task_left, p.sg_task_right):
            ok, message = self._gripper.run(task, INIT_STEPS, p.gripper_timeout)
            if not ok:
                return False, message
        self._gripper_initialised = True
        self.get_logger().info('SmartGrippers initialised and calibrated on '
                               f'{p.sg_task_left}, {p.sg_task_right}')
        return True, 'initialised'

    def _verify_jaws(self, task: str, target: float) -> tuple[bool, str]:
        """Read the jaw position back where the cell offers it (sg_position_symbol),
        until it is at the target or ``gripper_timeout`` passed: TRobSG runs MOVE_TO
        with \\NoWait, so a read right after the routine may see the fingers moving."""
        p = self.params
        if not p.sg_position_symbol:
            return jaw_verdict(target, None, p.sg_position_tolerance)
        read = poll(lambda: self._gripper.read_num(task, p.sg_position_module,
                                                   p.sg_position_symbol, p.gripper_timeout),
                    lambda answer: not answer[0] or jaw_verdict(
                        target, answer, p.sg_position_tolerance)[0],
                    p.gripper_timeout)
        return jaw_verdict(target, read, p.sg_position_tolerance)

    def _where(self) -> str:
        p = self.params
        return f'action {p.action_name}' if p.use_action else p.trajectory_topic

    def _send_and_follow(self, goal_handle, traj: ControllerTrajectory,
                         on_progress: Callable) -> tuple[bool, str]:
        """Send one trajectory and follow it on /joint_states; (arrived, message)."""
        p = self.params
        if not self.active:
            raise PushRefused('driver_node is not active: no trajectory is sent')
        if p.use_action and not self._action_client.server_is_ready():
            raise PushRefused(f'no FollowJointTrajectory server at {p.action_name}')
        reason = self.robot_not_ready()
        if reason:
            raise PushRefused(f'robot not ready: {reason}')
        self._check_fresh_after(self._now())
        # Stamped with the send time: the controller starts it then, whatever the
        # transport delay, and the tracker compares against the same start.
        t_sent = self._now()
        msg = conversions.trajectory_msg_from_controller(traj, conversions.time_msg(t_sent))
        run = _Run(goal_handle, traj, on_progress, self.real.tracker(traj, t_sent),
                   threading.Event())
        if p.use_action:
            self._send_goal(run, msg)
        else:
            self.traj_pub.publish(msg)
        if not p.wait_for_execution:
            # Sent is not arrived: only /joint_states can say the motion succeeded.
            return False, ('trajectory sent, arrival not checked (wait_for_execution:=false): '
                           'not a motion the robot confirmed')
        with self._run_lock:
            self._run = run
        # The monitor timer ends the run; the bound only matters if it stopped running.
        if not run.done.wait(run.tracker.deadline - self._now() + WATCHDOG_MARGIN):
            self._finish(run, False, 'monitor did not finish in time')
        with self._run_lock:
            self._run = None
        return run.outcome

    def _tick(self) -> None:
        """Check the running push against /joint_states (monitor_rate)."""
        with self._run_lock:
            run = self._run
        if run is None or run.done.is_set():
            return
        now = self._now()
        names = self.real.joint_names
        if run.goal_handle.is_cancel_requested:
            self._finish(run, False, 'canceled')
            return
        if not self.active:
            self._finish(run, False, 'driver_node deactivated')
            return
        if run.action_outcome is not None and not run.action_outcome[0]:
            self._finish(run, False, run.action_outcome[1])
            return
        reason = self.robot_not_ready()
        if reason:
            self._finish(run, False, f'robot state lost {now - run.tracker.t_sent:.2f} s '
                                     f'into the motion: {reason}')
            return
        positions = self.states.positions(names)
        status = run.tracker.step(now, positions, self.states.ages(names, now),
                                  self.states.sample_times(names))
        if status.state == FAULT:
            self._finish(run, False, status.message)
        elif status.state == ARRIVED:
            if not self.params.use_action:
                self._finish(run, True, status.message, hold=False)
            elif run.action_outcome is not None:
                self._finish(run, True, f'{status.message}; {run.action_outcome[1]}',
                             hold=False)
            elif now > run.tracker.deadline:
                self._finish(run, False, 'arrived, but no follow_joint_trajectory result '
                                         'by the deadline')
        else:
            run.ticks += 1
            if run.ticks % FEEDBACK_EVERY == 0:
                run.on_progress(status.elapsed, positions)

    def _finish(self, run: _Run, ok: bool, message: str, hold: bool = True) -> None:
        """End a run once; a failed or canceled one first commands a hold."""
        with self._run_lock:
            if run.outcome is not None:
                return
            run.outcome = (ok, message if ok or not hold else f'{message}; hold sent')
            handle = run.action_handle  # None: _on_goal_response cancels it on arrival
        if hold:
            try:   # NaN or stale joints are held where the trajectory has them now
                now = self._now()
                desired = run.trajectory.desired(now - run.tracker.t_sent)
                self.traj_pub.publish(conversions.trajectory_msg_from_controller(
                    self.real.hold(self.states, desired, now,
                                   run.tracker.tolerances.state_timeout)))
            except ValueError as err:
                self.get_logger().error(f'no hold sent: {err}')
            if handle is not None:
                handle.cancel_goal_async()
        run.done.set()

    # --------------------------------------------------------------- action
    def _send_goal(self, run: _Run, msg: JointTrajectory) -> None:
        goal = self._follow_type.Goal()
        goal.trajectory = msg
        path, final = goal_tolerances(run.trajectory, run.tracker.tolerances)
        goal.path_tolerance = [self._joint_tolerance(name=n, position=v) for n, v in path]
        goal.goal_tolerance = [self._joint_tolerance(name=n, position=v) for n, v in final]
        goal.goal_time_tolerance = conversions.duration_msg(self.params.goal_time_slack)
        future = self._action_client.send_goal_async(goal)
        future.add_done_callback(lambda f: self._on_goal_response(run, f))

    def _on_goal_response(self, run: _Run, future) -> None:
        """The controller took the goal or not. A run that already failed (a fault, a
        cancel: its hold went out before this answer) has the goal cancelled at once, or
        the controller would play the trajectory after the hold."""
        handle = future.result()
        if not handle.accepted:
            run.action_outcome = outcome_from_action_result(False)
            return
        with self._run_lock:
            run.action_handle = handle
            failed = run.outcome is not None and not run.outcome[0]
        if failed:
            handle.cancel_goal_async()
        handle.get_result_async().add_done_callback(
            lambda f: self._on_action_result(run, f))

    @staticmethod
    def _on_action_result(run: _Run, future) -> None:
        answer = future.result()
        run.action_outcome = outcome_from_action_result(
            True, answer.status, answer.result.error_code, answer.result.error_string)

    def destroy_node(self):
        if hasattr(self, '_kin_client') and pybullet.isConnected(self._kin_client):
            pybullet.disconnect(self._kin_client)
        super().destroy_node()


__all__ = ['RealDriverNode']
