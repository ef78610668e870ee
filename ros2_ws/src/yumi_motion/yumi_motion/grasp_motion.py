"""A grasp as timed joint-space paths of one real YuMi arm, checked before moving (no rclpy).

A grasp (``grasp_quality``'s: position = jaw centre or suction contact, rotation columns
x = jaw axis, z = approach, bin frame) becomes two paths of one arm, with the gripper
step between them (:class:`GraspPlan`):

1. ``approach``: a joint move from the arm's current configuration to the pre-grasp
   point (on the approach line, ``approach_height`` above the floor), then the
   Cartesian approach along the line to the grasp;
2. the gripper closes (parallel jaw) or the vacuum goes on (suction): not a joint motion,
   commanded by the node between the two trajectories;
3. ``lift``: ``lift_height`` (0.10 m) straight up;
4. ``place`` (with a ``place_pose``): a tilted tool turns upright about the fingertip
   (a wrist move, the fingertip dipping at most :data:`TURN_DIP`), straight up to the
   carry height if the lift ended lower, a joint move (fingertip above the carry height) to
   :data:`PLACE_CLEARANCE` above the place point (or the carry height, if higher), and
   the Cartesian descent to it. The carry height (:func:`carry_floor`) is
   ``min_transit_height`` plus the grasp's height: the held object hangs at most that far
   below the fingertip, so the object, not only the fingers, clears the walls;
5. the gripper opens (GRIP_OUT) or the vacuum goes off: the node's release step;
6. ``return``: straight back up to the point above the place, then a joint move home
   (the arm clear of the bin).

The place point is checked by :func:`check_place_pose`: finite, the tool pointing
within :data:`MAX_TILT_DEG` of straight down, outside the bin (at least
:data:`PLACE_WALL_CLEARANCE` beyond the workspace's footprint, the bin interior less
the tool's half width) and inside the layout's ``place_min``..``place_max``.

The fingertip (the IK's tool point) goes to the jaw centre moved half a finger length
along the approach (the pads are centred on the jaw centre, as ``grasp_quality`` models
the YuMi fingers), but never below ``min_push_height`` above the floor: there the
approach stops short, as the simulated gripper's guarded approach stops on the floor. A
suction grasp puts the tool point on the contact. The IK turns the tool to the grasp's
frame (tool axis = approach, the fingers opening along the jaw axis: the grasp and its
flip are tried, a cup four turns about its axis); grasps whose approach is more than
:data:`MAX_TILT_DEG` from vertical are refused, never executed differently. Every point is checked
against the layout's workspace and the floor (``min_push_height``), every path against
the joint limits, the transit height and the joint speeds, before anything moves.
"""

from dataclasses import dataclass, replace
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core import reach
from push_core.frames import check_pose, invert_transform, transform_points
from push_core.gripper import approach_tilt_deg, MAX_APPROACH_TILT_DEG, ParallelJawGripper
from scipy.spatial.transform import Rotation
from yumi_motion.cell_layout import CellLayout
from yumi_motion.grasp_request import check_grasp
from yumi_motion.push_motion import (_arm_order, _check_transit, _joint_move,
                                     _segment_times, _transit)
from yumi_motion.yumi import IkError, upright, YumiKinematics

#: Largest angle between a grasp's approach and straight down that is executed, degrees:
#: push_core.gripper's one limit, which grasp quality samples within.
MAX_TILT_DEG = MAX_APPROACH_TILT_DEG
#: Lift after the gripper step, m [issue 12: 0.10 m].
LIFT_HEIGHT = 0.10
#: driver_node's default ``place_pose`` (bin frame, x y z qx qy qz qw): 0.22 m along -y,
#: beyond the bin's far wall (away from the robot; the default interior ends at 0.15 m),
#: the fingertip 0.15 m above the bin floor (above a low output bin there), pointing
#: down, jaw axis bin x. Both arms reach it from every part of the default bin (a
#: point beyond the +x or -x wall is reached by one arm only).
DEFAULT_PLACE_POSE = (0.0, -0.22, 0.15, 1.0, 0.0, 0.0, 0.0)
#: The arm comes down to the place point, and retreats, from this far above it, m.
PLACE_CLEARANCE = 0.05
#: A tool axis this far from straight down at the end of the lift is turned upright
#: before the carry, rad.
UPRIGHT_TOL = math.radians(0.5)
#: How far the fingertip may dip while the tool turns upright after the lift, m.
TURN_DIP = 0.01
#: The place point's distance beyond the workspace's footprint (the wall, and half an
#: object held over it), m.
PLACE_WALL_CLEARANCE = 0.05


def carry_floor(layout: CellLayout, grasp_tool_z: float) -> float:
    """Lowest height above the bin floor of the tool point carrying a picked object, m.

    The object rested on the floor (or on other objects) when the tool point grasped it
    ``grasp_tool_z`` above the floor, so it hangs at most that far below the tool point:
    ``min_transit_height`` plus that keeps the whole object above the walls, as
    ``min_transit_height`` keeps the empty gripper.
    """
    return layout.min_transit_height + max(0.0, float(grasp_tool_z))


class GraspRefused(ValueError):
    """A grasp that violates a limit or cannot be executed; nothing was moved."""


@dataclass(frozen=True)
class GraspPlan:
    """The two timed paths of one arm and what the gripper does between them.

    Attributes
    ----------
    arm : str
    kind : str
        'parallel_jaw' or 'suction'.
    width : float
        Jaw opening of the grasp, m (0 for suction).
    approach_q, lift_q : (n, 7), (k, 7) float64
        Joint positions, chain order; ``approach_q[0]`` is the configuration planned
        from, ``lift_q[0]`` the grasp configuration (the end of the approach).
    approach_t, lift_t : (n,), (k,) float64
        Seconds from the start of each path, strictly increasing, starting at 0.
    approach_tcp, lift_tcp : (n, 3), (k, 3) float64
        FK fingertip positions, bin frame (NaN for the first approach waypoint).
    tcp_grasp : (3,) float64
        The fingertip at the grasp, bin frame.
    line_start : int
        Index of the pre-grasp waypoint in ``approach_q``: the joint move ends there,
        the Cartesian approach starts.
    place_q, place_t, place_tcp, return_q, return_t, return_tcp : arrays or None
        With a place pose: the place path from the end of the lift (``place_q[0] ==
        lift_q[-1]``) to the place point and the return path from there
        (``return_q[0] == place_q[-1]``) to home, as the other paths; None without.
    place_point : (3,) float64 or None
        The fingertip at the place, bin frame.
    """

    arm: str
    kind: str
    width: float
    approach_q: NDArray[np.float64]
    approach_t: NDArray[np.float64]
    approach_tcp: NDArray[np.float64]
    lift_q: NDArray[np.float64]
    lift_t: NDArray[np.float64]
    lift_tcp: NDArray[np.float64]
    tcp_grasp: NDArray[np.float64]
    line_start: int = 0
    place_q: NDArray[np.float64] | None = None
    place_t: NDArray[np.float64] | None = None
    place_tcp: NDArray[np.float64] | None = None
    return_q: NDArray[np.float64] | None = None
    return_t: NDArray[np.float64] | None = None
    return_tcp: NDArray[np.float64] | None = None
    place_point: NDArray[np.float64] | None = None


def check_place_pose(pose: ArrayLike, layout: CellLayout) -> tuple[NDArray, NDArray]:
    """(position (3,), rotation (3, 3)) of a place pose (bin frame), checked.

    Raises
    ------
    GraspRefused
        Not 7 finite values with a non-zero quaternion, the tool tilted more than
        :data:`MAX_TILT_DEG` from straight down, a point within the bin's footprint
        (less than :data:`PLACE_WALL_CLEARANCE` beyond the workspace), or outside the
        layout's ``place_min``..``place_max``.
    """
    try:
        arr = check_pose(pose, 'place_pose')
    except ValueError as exc:
        raise GraspRefused(str(exc)) from None
    position, rotation = arr[:3], Rotation.from_quat(arr[3:]).as_matrix()
    tilt = approach_tilt_deg(rotation[:, 2])
    if tilt > MAX_TILT_DEG:
        raise GraspRefused(f'place_pose tool axis {tilt:.1f} deg from straight down: the '
                           f'driver places within {MAX_TILT_DEG:.0f} deg of it')
    lo = np.asarray(layout.workspace_min, dtype=np.float64)[:2] - PLACE_WALL_CLEARANCE
    hi = np.asarray(layout.workspace_max, dtype=np.float64)[:2] + PLACE_WALL_CLEARANCE
    if np.all(position[:2] > lo) and np.all(position[:2] < hi):
        raise GraspRefused(f'place_pose point {np.round(position, 4).tolist()} is inside '
                           f'the bin: it must be beyond the footprint '
                           f'{np.round(lo, 4).tolist()}..{np.round(hi, 4).tolist()} (the '
                           f'workspace and {PLACE_WALL_CLEARANCE} m)')
    p_lo = np.asarray(layout.place_min, dtype=np.float64)
    p_hi = np.asarray(layout.place_max, dtype=np.float64)
    if np.any(position < p_lo) or np.any(position > p_hi):
        raise GraspRefused(f'place_pose point {np.round(position, 4).tolist()} is outside '
                           f"the layout's place limits {p_lo.tolist()}..{p_hi.tolist()}")
    return position, rotation


def grasp_points(kind: str, position: NDArray, rotation: NDArray, layout: CellLayout,
                 jaw: ParallelJawGripper) -> tuple[NDArray, NDArray, NDArray]:
    """(pre-grasp, grasp, lifted) fingertip points, bin frame, checked.

    Raises
    ------
    GraspRefused
        An approach tilted more than :data:`MAX_TILT_DEG`, or a point outside the
        workspace or below ``min_push_height`` above the floor.
    """
    approach = rotation[:, 2] / np.linalg.norm(rotation[:, 2])
    tilt = approach_tilt_deg(approach)
    if tilt > MAX_TILT_DEG:
        raise GraspRefused(f'approach {tilt:.1f} deg from vertical: the driver executes '
                           f'grasps within {MAX_TILT_DEG:.0f} deg of straight down')
    if position[2] < layout.min_push_height:
        raise GraspRefused(f'grasp point {position[2]:.4f} m above the floor, below '
                           f'min_push_height {layout.min_push_height} m')
    # Below min_push_height the fingertips stop there, as the simulated gripper's
    # guarded approach stops on the floor (the pads, 40 mm long, still span the jaw
    # centre's height band less the difference); push_core.reach is grasp quality's too.
    tcp = reach.fingertips(kind, position, approach, jaw.finger_length,
                           layout.min_push_height)[0]
    pre = reach.pre_grasp_points(tcp, approach, layout.approach_height)[0]
    lifted = tcp + np.array([0.0, 0.0, LIFT_HEIGHT])
    lo = np.asarray(layout.workspace_min, dtype=np.float64)
    hi = np.asarray(layout.workspace_max, dtype=np.float64)
    for name, point in (('grasp', tcp), ('pre-grasp', pre), ('lift', lifted)):
        # The pre-grasp and lift points may be above the workspace box (transit space).
        inside = np.all(point[:2] >= lo[:2]) and np.all(point[:2] <= hi[:2])
        if not inside or (name == 'grasp' and point[2] > hi[2]):
            raise GraspRefused(f'{name} point {np.round(point, 4).tolist()} is outside the '
                               f'workspace {lo.tolist()}..{hi.tolist()}')
    return pre, tcp, lifted


def tool_rotations(kind: str, rotation: NDArray, world_T_bin: NDArray) -> list:
    """World tool orientations (3, 3) to try for a grasp of bin-frame ``rotation``.

    The tool axis is the grasp's approach (tilted as the grasp is); parallel jaw: the
    fingers open along the jaw axis, either way round; suction: the cup is round, so
    four turns about the approach.
    """
    world = world_T_bin[:3, :3] @ np.asarray(rotation, dtype=np.float64)
    turns = (0.0, math.pi) if kind == 'parallel_jaw' else (
        0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi)
    return [world @ Rotation.from_euler('z', turn).as_matrix() for turn in turns]


def plan_grasp(kin: YumiKinematics, layout: CellLayout, kind: str, position: ArrayLike,
               orientation: ArrayLike, width: float, q_start: dict | None = None,
               jaw: ParallelJawGripper | None = None,
               place_pose: ArrayLike | None = None) -> GraspPlan:
    """Plan a grasp (bin frame) for the first arm and tool yaw that can execute it.

    Parameters
    ----------
    kin : YumiKinematics
        Kinematics whose world frame is ``kin.world_T_bin`` away from the bin frame.
    layout : CellLayout
    kind, position, orientation, width
        As :func:`yumi_motion.grasp_request.check_grasp` takes them.
    q_start : dict, optional
        Current joint positions per arm (default: home).
    place_pose : (7,) float, optional
        Where the object is put down (bin frame, see :func:`check_place_pose`): the plan
        then has the place and return paths, and only an arm that reaches both the grasp
        and the place is chosen. None: the plan ends with the lift.

    Raises
    ------
    GraspRefused
        A bad grasp or place pose, a limit violated, or no arm reaching the grasp (and
        the place) within its limits.
    """
    jaw = jaw or ParallelJawGripper()
    try:
        grasp = check_grasp(kind, position, orientation, width, None, (), jaw)
    except ValueError as exc:
        raise GraspRefused(str(exc)) from None
    place = None
    if place_pose is not None:
        place_pos, place_rot = check_place_pose(place_pose, layout)
        place = (place_pos, tool_rotations('parallel_jaw', place_rot, kin.world_T_bin))
    pts_bin = grasp_points(grasp.kind, grasp.position, grasp.rotation, layout, jaw)
    pre, tcp, lifted = transform_points(kin.world_T_bin, np.array(pts_bin))
    mid_base = transform_points(invert_transform(kin.world_T_base), tcp[None])[0]
    reasons = []
    for arm in _arm_order(layout, mid_base):
        q0 = kin.home(arm) if not q_start or arm not in q_start else np.asarray(q_start[arm])
        for tool in tool_rotations(grasp.kind, grasp.rotation, kin.world_T_bin):
            try:
                plan = _plan_arm(kin, layout, arm, tool, (pre, tcp, lifted), q0, grasp)
                if place is None:
                    return plan
                return _with_place(kin, layout, plan, place, reasons)
            except IkError as exc:
                reasons.append(str(exc))
            finally:
                kin.set_arm(arm, kin.home(arm))
    raise GraspRefused('grasp is not reachable: ' + '; '.join(dict.fromkeys(reasons)))


def _with_place(kin: YumiKinematics, layout: CellLayout, plan: GraspPlan, place,
                reasons: list) -> GraspPlan:
    """``plan`` with the place and return paths, for the first place orientation that works.

    Raises
    ------
    IkError
        No place orientation is reachable by the plan's arm (each reason is in
        ``reasons``).
    """
    place_bin, tools = place
    floor = carry_floor(layout, plan.tcp_grasp[2])
    above_bin = place_bin + [0.0, 0.0, PLACE_CLEARANCE]
    above_bin[2] = max(above_bin[2], floor)
    above, point = transform_points(kin.world_T_bin, np.array([above_bin, place_bin]))
    arm = plan.arm
    joint_speed = kin.speed * layout.joint_speed_scale
    speed = min(layout.approach_speed, layout.max_push_speed)
    bin_T_world = invert_transform(kin.world_T_bin)
    lift_end_q = plan.lift_q[-1]
    lift_end = transform_points(kin.world_T_bin, plan.lift_tcp[-1:])[0]
    for tool in tools:
        try:
            # Up to the carry height first if the lift ended lower (the joint move must
            # not sweep the held object through the walls), across, down to the place.
            qs, ts, tcps = [lift_end_q[None]], [np.array([0.0])], [lift_end[None]]
            t_end, q_end = 0.0, lift_end_q
            z_bin = plan.lift_tcp[-1, 2]
            tilted = _rotation_of(kin, arm, lift_end_q)
            if -tilted[2, 2] < math.cos(UPRIGHT_TOL):
                # A tilted grasp's tool turns upright about the fingertip at the end of
                # the lift, a wrist move (the held object may swing down TURN_DIP): the
                # carry and the place are planned as for a vertical grasp from there.
                q_end = kin.solve(arm, lift_end, 0.0, lift_end_q, upright(tilted))
                q_turn, t_turn = _joint_move(lift_end_q, q_end, joint_speed, 0.0)
                tcp_turn = _check_transit(kin, layout, arm, q_turn, z_bin - TURN_DIP)
                qs.append(q_turn)
                ts.append(t_turn)
                tcps.append(tcp_turn)
                t_end = t_turn[-1]
            rise = max(layout.approach_height, floor)
            if z_bin < rise:
                raised = lift_end + kin.world_T_bin[:3, :3] @ [0.0, 0.0, rise - z_bin]
                up = kin.follow_line(arm, lift_end, raised, 0.0, q_end,
                                     _rotation_of(kin, arm, q_end))
                t_up = _segment_times(up.q, up.tcp, speed, joint_speed, t_end)
                qs.append(up.q[1:])
                ts.append(t_up[1:])
                tcps.append(up.tcp[1:])
                t_end, q_end = t_up[-1], up.q[-1]
            down = kin.follow_line(arm, above, point, 0.0, kin.ready(arm), tool)
            try:
                q_move, t_move, tcp_move = _transit(kin, layout, arm, q_end, down.q[0],
                                                    joint_speed, t_end, floor)
            except IkError:
                # The joint move sags below the carry height: across in a straight line
                # at it (the tool as it is), then turn to the place orientation there.
                across = kin.follow_line(arm, tcps[-1][-1], above, 0.0, q_end,
                                         _rotation_of(kin, arm, q_end))
                t_across = _segment_times(across.q, across.tcp, speed, joint_speed, t_end)
                q_turn, t_turn, tcp_turn = _transit(kin, layout, arm, across.q[-1],
                                                    down.q[0], joint_speed, t_across[-1],
                                                    floor)
                q_move = np.concatenate([across.q[1:], q_turn])
                t_move = np.concatenate([t_across[1:], t_turn])
                tcp_move = np.concatenate([across.tcp[1:], tcp_turn])
            t_down = _segment_times(down.q, down.tcp, speed, joint_speed, t_move[-1])
            qs += [q_move, down.q[1:]]
            ts += [t_move, t_down[1:]]
            tcps += [tcp_move, down.tcp[1:]]
            q_p, t_p, tcp_p = np.concatenate(qs), np.concatenate(ts), np.concatenate(tcps)
            back = kin.follow_line(arm, point, above, 0.0, down.q[-1], tool)
            t_back = _segment_times(back.q, back.tcp, speed, joint_speed, 0.0)
            q_home, t_home, tcp_home = _transit(kin, layout, arm, back.q[-1], kin.home(arm),
                                                joint_speed, t_back[-1])
            # The return starts exactly where the place ends (the line's IK re-solves it).
            q_r = np.concatenate([q_p[-1:], back.q[1:], q_home])
            t_r = np.concatenate([t_back, t_home])
            tcp_r = np.concatenate([back.tcp, tcp_home])
            if not (kin.within_limits(q_p) and kin.within_limits(q_r)):
                raise IkError(f'{arm} arm place path leaves the joint limits')
            return replace(plan, place_q=q_p, place_t=t_p,
                           place_tcp=transform_points(bin_T_world, tcp_p),
                           return_q=q_r, return_t=t_r,
                           return_tcp=transform_points(bin_T_world, tcp_r),
                           place_point=np.asarray(place_bin, dtype=np.float64))
        except IkError as exc:
            reasons.append(f'place: {exc}')
    raise IkError(f'{arm} arm cannot reach the place_pose')


def _rotation_of(kin: YumiKinematics, arm: str, q: NDArray) -> NDArray:
    """World tool orientation (3, 3) at ``q``."""
    return np.asarray(kin.fk(arm, q)[1])


def _plan_arm(kin: YumiKinematics, layout: CellLayout, arm: str, tool: NDArray, points,
              q_start: NDArray, grasp) -> GraspPlan:
    pre, tcp, lifted = points
    joint_speed = kin.speed * layout.joint_speed_scale
    speed = min(layout.approach_speed, layout.max_push_speed)
    approach = kin.follow_line(arm, pre, tcp, 0.0, kin.ready(arm), tool)
    lift = kin.follow_line(arm, tcp, lifted, 0.0, approach.q[-1], tool)
    q_move, t_move, tcp_move = _transit(kin, layout, arm, q_start, approach.q[0],
                                        joint_speed, 0.0)
    t_line = _segment_times(approach.q, approach.tcp, speed, joint_speed, t_move[-1])
    q_a = np.concatenate([q_start[None], q_move, approach.q[1:]])
    t_a = np.concatenate([[0.0], t_move, t_line[1:]])
    tcp_a = np.concatenate([np.full((1, 3), np.nan), tcp_move, approach.tcp[1:]])
    t_l = _segment_times(lift.q, lift.tcp, speed, joint_speed, 0.0)
    if not (kin.within_limits(q_a) and kin.within_limits(lift.q)):
        raise IkError(f'{arm} arm grasp path leaves the joint limits')
    bin_T_world = invert_transform(kin.world_T_bin)
    valid = np.all(np.isfinite(tcp_a), axis=1)
    tcp_a[valid] = transform_points(bin_T_world, tcp_a[valid])
    return GraspPlan(arm=arm, kind=grasp.kind, width=grasp.width, approach_q=q_a,
                     approach_t=t_a, approach_tcp=tcp_a, lift_q=lift.q, lift_t=t_l,
                     lift_tcp=transform_points(bin_T_world, lift.tcp),
                     tcp_grasp=transform_points(bin_T_world, tcp[None])[0],
                     line_start=len(q_move))


__all__ = ['check_place_pose', 'DEFAULT_PLACE_POSE', 'GraspPlan', 'GraspRefused', 'LIFT_HEIGHT',
           'MAX_TILT_DEG', 'PLACE_CLEARANCE', 'plan_grasp']
