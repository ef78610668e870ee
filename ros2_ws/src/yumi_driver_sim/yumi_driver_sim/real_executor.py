"""The real YuMi's push: plan, check, build the controller trajectory, follow it (no rclpy).

:class:`RealExecutor` turns a push (bin frame) into a :class:`ControllerTrajectory` of
every controller joint from the arms' fresh ``/joint_states`` (refused, with the
reason, when they are missing or stale, when an arm reports positions outside its
limits, or when anything sent would leave the workspace, speed or joint limits), and
starts a :class:`~yumi_driver_sim.tracking.TrajectoryTracker` on it. The node only
moves messages.
"""

from dataclasses import dataclass
import threading
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import invert_transform, transform_points
from yumi_driver_sim.driver_params import RealParams
from yumi_driver_sim.tracking import JointStateBuffer, Tolerances, TrajectoryTracker
from yumi_driver_sim.trajectory import (arm_positions, check_trajectory_limits,
                                        check_velocity_limit, ControllerTrajectory,
                                        hold_trajectory, retime_for_velocity,
                                        trajectory_from_plan)
from yumi_motion.cell_layout import CellLayout
from yumi_motion.grasp_motion import GraspPlan, plan_grasp
from yumi_motion.push_motion import plan_push, PushPlan, PushRefused
from yumi_motion.yumi import ARMS, CHAIN_ORDER, joint_name, YumiKinematics

#: What the driver assumes and does not command itself; logged at start.
ASSUMPTIONS = (
    'the jaws are closed before a push (the paper pushes with closed jaws; this driver '
    'does not command the SmartGripper: close them with abb_rws_client ~/set_sg_command '
    'GRIP_IN + ~/run_sg_routine, or in the RAPID program, before dry_run:=false)',
    'joint_trajectory_controller is active (abb_ros2); motors on, AUTO, RAPID running and '
    'EGM joint motion are read from abb_rws_client unless robot_state_check:=false',
    'the arm that does not push is held at its /joint_states positions (refused while '
    'its fingertip is over the bin)',
)


#: The arm that does not move must have its fingertip at least this far outside the
#: workspace's footprint (bin frame x, y), m: away from the bin, as at home (about
#: 0.16 m beyond it), never left in it after a failed motion.
IDLE_ARM_MARGIN = 0.05


def idle_arm_reason(kin: YumiKinematics, layout: CellLayout, arm: str, q: ArrayLike) -> str:
    """'' when ``arm`` at joint positions ``q`` (chain order) is clear of the bin: its
    fingertip outside the workspace footprint grown by :data:`IDLE_ARM_MARGIN`; else
    why not. Nothing checks the two arms against each other along a path, so the arm
    that does not move is required to be away from where the other one works (a grasp
    that failed at the close leaves its arm in the bin)."""
    tip, _ = kin.fk(arm, q)
    x, y, _ = transform_points(invert_transform(kin.world_T_bin), np.asarray(tip)[None])[0]
    lo = np.asarray(layout.workspace_min[:2]) - IDLE_ARM_MARGIN
    hi = np.asarray(layout.workspace_max[:2]) + IDLE_ARM_MARGIN
    if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]:
        return (f'the {arm} arm is over the bin (fingertip at x {x:.3f}, y {y:.3f} m, bin '
                f'frame; it must be {IDLE_ARM_MARGIN} m outside the workspace footprint): '
                f'the other arm could meet it; bring it home first')
    return ''


@dataclass(frozen=True)
class PreparedPush:
    """A checked push: the plan, what is sent, and a one-line summary."""

    plan: PushPlan
    trajectory: ControllerTrajectory
    summary: str


@dataclass(frozen=True)
class _Path:
    """One arm's timed path, as :func:`trajectory_from_plan` reads a plan."""

    arm: str
    q: NDArray[np.float64]
    t: NDArray[np.float64]


@dataclass(frozen=True)
class PreparedGrasp:
    """A checked grasp: the plan, the trajectories sent, and a one-line summary.

    ``lift``, ``place`` and ``ret`` (return) are built from the planned configurations
    where they start; the node rebuilds each from the joint states where the previous
    step ended before sending it (:meth:`RealExecutor.path_from`). ``place`` and
    ``ret`` are None for a plan without a place pose.
    """

    plan: GraspPlan
    approach: ControllerTrajectory
    lift: ControllerTrajectory
    summary: str
    place: Optional[ControllerTrajectory] = None
    ret: Optional[ControllerTrajectory] = None

    def duration(self) -> float:
        """Seconds of all the trajectories (the gripper steps between them not counted)."""
        return sum(t.duration for t in (self.approach, self.lift, self.place, self.ret)
                   if t is not None)


class RealExecutor:
    """Plans pushes for the real YuMi and follows them (one at a time).

    Parameters
    ----------
    kin : YumiKinematics
        On its own pybullet client, world frame ``kin.world_T_bin`` from the bin.
    layout : CellLayout
    params : RealParams
    """

    def __init__(self, kin: YumiKinematics, layout: CellLayout, params: RealParams):
        self.kin = kin
        self.layout = layout
        self.params = params
        self.joint_names = params.joints()
        self.lock = threading.Lock()
        self._bin_T_world = invert_transform(kin.world_T_bin)

    def tolerances(self) -> Tolerances:
        p = self.params
        return Tolerances(goal=p.goal_tolerance, path=p.path_tolerance,
                          goal_time_slack=p.goal_time_slack,
                          state_timeout=p.joint_state_timeout)

    def _start_state(self, states: JointStateBuffer, now: float) -> tuple[NDArray, str, dict]:
        """Controller-ordered start positions, where they came from, and per arm.

        Raises
        ------
        PushRefused
            Missing or stale joint states (unless dry_run), or an arm outside its limits.
        """
        q_now, start_from = self._start_positions(states, now)
        current = arm_positions(self.joint_names, q_now, self.params.joint_prefix)
        for arm, q in current.items():
            if not self.kin.within_limits(q):
                raise PushRefused(f'{arm} arm reports joint positions outside the limits')
        return q_now, start_from, current

    def _start_positions(self, states: JointStateBuffer, now: float) -> tuple[NDArray, str]:
        p = self.params
        try:
            return states.check_fresh(self.joint_names, now, p.joint_state_timeout,
                                      p.joint_states_topic), 'joint states'
        except ValueError as exc:
            if not p.dry_run:
                raise PushRefused(str(exc)) from None
        # dry_run without fresh joint states: plan from home, nothing is sent.
        q = states.positions(self.joint_names)
        q[np.isnan(q)] = 0.0
        for arm in ARMS:
            for n, value in zip(CHAIN_ORDER, self.kin.home(arm)):
                name = joint_name(arm, n, p.joint_prefix)
                if name in self.joint_names:
                    q[self.joint_names.index(name)] = value
        return q, 'home (no joint states)'

    def prepare(self, start: ArrayLike, end: ArrayLike, states: JointStateBuffer,
                now: float, speed: Optional[float] = None) -> PreparedPush:
        """Plan and check a push from the current joint states.

        Raises
        ------
        PushRefused
            Missing or stale joint states (unless dry_run), an arm outside its
            limits, an unreachable push, or a trajectory outside any limit.
        """
        q_now, start_from, current = self._start_state(states, now)
        with self.lock:
            plan = plan_push(self.kin, self.layout, start, end, speed, q_start=current)
            self._check_idle_arm(plan.arm, current)
        traj = self.controller_trajectory(plan, q_now)
        summary = (f'{plan.arm} arm from {start_from}, {len(traj.times)} points x '
                   f'{len(self.joint_names)} joints, {traj.duration:.2f} s')
        return PreparedPush(plan, traj, summary)

    def prepare_grasp(self, kind: str, position: ArrayLike, orientation: ArrayLike,
                      width: float, states: JointStateBuffer, now: float,
                      place_pose: Optional[ArrayLike] = None) -> PreparedGrasp:
        """Plan and check a grasp (see :mod:`yumi_motion.grasp_motion`), and with
        ``place_pose`` (bin frame) its place and return.

        Raises
        ------
        ValueError
            (GraspRefused or PushRefused) Missing or stale joint states (unless
            dry_run), an arm outside its limits, an unreachable grasp or place pose,
            a place pose outside the layout's limits, or a trajectory outside any limit.
        """
        q_now, start_from, current = self._start_state(states, now)
        with self.lock:
            plan = plan_grasp(self.kin, self.layout, kind, position, orientation, width,
                              q_start=current, place_pose=place_pose)
            self._check_idle_arm(plan.arm, current)
        approach = self.controller_trajectory(
            _Path(plan.arm, plan.approach_q, plan.approach_t), q_now)
        lift = self.path_from(plan, 'lift', approach.final)
        place = ret = None
        steps = [('approach', approach), ('lift', lift)]
        if plan.place_q is not None:
            place = self.path_from(plan, 'place', lift.final)
            ret = self.path_from(plan, 'return', place.final)
            steps += [('place', place), ('return', ret)]
        summary = (f'{plan.kind} with the {plan.arm} arm from {start_from}: '
                   + ', '.join(f'{name} {len(t.times)} points {t.duration:.2f} s'
                               for name, t in steps)
                   + f', x {len(self.joint_names)} joints')
        return PreparedGrasp(plan, approach, lift, summary, place, ret)

    def _check_idle_arm(self, moving: str, current: dict) -> None:
        """PushRefused unless the arm other than ``moving`` is clear of the bin
        (:func:`idle_arm_reason`, at its ``current`` joint positions)."""
        other = 'right' if moving == 'left' else 'left'
        if other in current:
            reason = idle_arm_reason(self.kin, self.layout, other, current[other])
            if reason:
                raise PushRefused(reason)

    def path_from(self, plan: GraspPlan, which: str,
                  q_controller: ArrayLike) -> ControllerTrajectory:
        """The plan's ``which`` path ('lift', 'place' or 'return') from the controller
        joints at ``q_controller`` (the other arm held).

        Raises
        ------
        PushRefused
            If the path leaves a limit from there.
        """
        q, t = getattr(plan, f'{which}_q'), getattr(plan, f'{which}_t')
        return self.controller_trajectory(_Path(plan.arm, q, t),
                                          np.asarray(q_controller, dtype=np.float64))

    def lift_from(self, plan: GraspPlan, q_controller: ArrayLike) -> ControllerTrajectory:
        """The lift from the controller joints at ``q_controller`` (:meth:`path_from`)."""
        return self.path_from(plan, 'lift', q_controller)

    def controller_trajectory(self, path, q_controller: ArrayLike) -> ControllerTrajectory:
        """``path`` (a plan: arm, q, t) from ``q_controller``, the other arm held, slowed
        to ``max_joint_velocity * speed_override`` and checked against every limit.

        Raises
        ------
        PushRefused
            If it leaves the joint position or speed limits.
        """
        p = self.params
        traj = trajectory_from_plan(path, self.joint_names, q_controller, p.joint_prefix,
                                    p.start_delay)
        traj = retime_for_velocity(traj, p.max_joint_velocity, p.speed_override)
        check_trajectory_limits(traj, self.kin, p.joint_prefix)
        check_velocity_limit(traj, p.max_joint_velocity)
        return traj

    def tracker(self, prepared, t_sent: float) -> TrajectoryTracker:
        """A tracker of ``prepared`` (a PreparedPush, or a ControllerTrajectory)."""
        traj = getattr(prepared, 'trajectory', prepared)
        return TrajectoryTracker(traj, self.tolerances(), t_sent)

    def hold(self, states: JointStateBuffer, fallback: Optional[ArrayLike] = None,
             now: Optional[float] = None, timeout: Optional[float] = None
             ) -> ControllerTrajectory:
        """Every controller joint where /joint_states last put it; a joint whose last
        reading is not finite (never received, NaN), or older than ``timeout`` at
        ``now`` when both are given, where ``fallback`` (controller order, e.g. the
        trajectory's desired positions now) has it, never NaN. A stale reading is where
        the arm was before it moved on: a hold there would command it back (at 3 rad/s,
        0.6 rad in 0.2 s) where the setpoint it was tracking is within the path
        tolerance of it."""
        q = states.positions(self.joint_names)
        if fallback is not None:
            usable = np.isfinite(q)
            if now is not None and timeout is not None:
                usable &= states.ages(self.joint_names, now) <= timeout
            q = np.where(usable, q, np.asarray(fallback, dtype=np.float64))
        missing = [n for n, v in zip(self.joint_names, q) if not np.isfinite(v)]
        if missing:
            raise ValueError(f'no finite position to hold for {missing}')
        return hold_trajectory(self.joint_names, q)

    def feedback(self, prepared: PreparedPush, elapsed: float,
                 positions: NDArray) -> Optional[tuple[float, NDArray]]:
        """(progress along the push, fingertip (3,) bin frame from FK of the actual joints).

        None before the push phase starts. Progress counts the push waypoints whose
        time has passed.
        """
        plan = prepared.plan
        idx = plan.push_indices()
        # The trajectory drops the plan's first waypoint and may be slowed (retimed).
        t_push = prepared.trajectory.times[np.maximum(idx - 1, 0)]
        k = int(np.searchsorted(t_push, elapsed))
        if k == 0:
            return None
        q_arm = arm_positions(self.joint_names, positions, self.params.joint_prefix)
        if plan.arm in q_arm and np.all(np.isfinite(q_arm[plan.arm])):
            with self.lock:
                tcp_world = self.kin.fk(plan.arm, q_arm[plan.arm])[0]
            tcp = transform_points(self._bin_T_world, np.asarray(tcp_world)[None])[0]
        else:
            tcp = plan.tcp_bin[idx[min(k, len(idx)) - 1]]
        return min(1.0, k / len(idx)), tcp

    def planned_feedback(self, prepared: PreparedPush):
        """[(progress, tcp)] of the planned push waypoints (dry run: nothing to follow)."""
        idx = prepared.plan.push_indices()
        return [((k + 1) / len(idx), prepared.plan.tcp_bin[i]) for k, i in enumerate(idx)]
