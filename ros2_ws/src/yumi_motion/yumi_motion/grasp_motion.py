"""A grasp as timed joint-space paths of one real YuMi arm, checked before moving (no rclpy).

A grasp (``grasp_quality``'s: position = jaw centre or suction contact, rotation columns
x = jaw axis, z = approach, bin frame) becomes two paths of one arm, with the gripper
step between them (:class:`GraspPlan`):

1. ``approach``: a joint move from the arm's current configuration to the pre-grasp
   point (on the approach line, ``approach_height`` above the floor), then the
   Cartesian approach along the line to the grasp;
2. the gripper closes (parallel jaw) or the vacuum goes on (suction): not a joint motion,
   commanded by the node between the two trajectories;
3. ``lift``: ``lift_height`` (0.10 m) straight up.

The fingertip (the IK's tool point) goes to the jaw centre moved half a finger length
along the approach (the pads are centred on the jaw centre, as ``grasp_quality`` models
the YuMi fingers), but never below ``min_push_height`` above the floor: there the
approach stops short, as the simulated gripper's guarded approach stops on the floor. A
suction grasp puts the tool point on the contact. The stand-in's IK
points the tool straight down (tool yaw free), so grasps whose approach is more than
:data:`MAX_TILT_DEG` from vertical are refused, never executed differently; the jaw axis
sets the tool yaw (the fingers open along the tool's x axis). Every point is checked
against the layout's workspace and the floor (``min_push_height``), every path against
the joint limits, the transit height and the joint speeds, before anything moves.
"""

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import invert_transform, transform_points
from push_core.gripper import MAX_APPROACH_TILT_DEG, ParallelJawGripper
from yumi_motion.cell_layout import CellLayout
from yumi_motion.grasp_request import check_grasp
from yumi_motion.push_motion import _arm_order, _segment_times, _transit
from yumi_motion.yumi import IkError, YumiKinematics

#: Largest angle between a grasp's approach and straight down that is executed, degrees:
#: push_core.gripper's one limit, which grasp quality samples within.
MAX_TILT_DEG = MAX_APPROACH_TILT_DEG
#: Lift after the gripper step, m [issue 12: 0.10 m].
LIFT_HEIGHT = 0.10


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
    tilt = math.degrees(math.acos(float(np.clip(-approach[2], -1.0, 1.0))))
    if tilt > MAX_TILT_DEG:
        raise GraspRefused(f'approach {tilt:.1f} deg from vertical: the driver executes '
                           f'grasps within {MAX_TILT_DEG:.0f} deg of straight down')
    if position[2] < layout.min_push_height:
        raise GraspRefused(f'grasp point {position[2]:.4f} m above the floor, below '
                           f'min_push_height {layout.min_push_height} m')
    tcp = position + (0.5 * jaw.finger_length if kind == 'parallel_jaw' else 0.0) * approach
    if tcp[2] < layout.min_push_height:
        # The fingertips would reach below the allowed height: they stop there, as the
        # simulated gripper's guarded approach stops on the floor (the pads, 40 mm
        # long, still span the jaw centre's height band less the difference).
        tcp = tcp - approach * (layout.min_push_height - tcp[2]) / -approach[2]
    height = max(layout.approach_height, tcp[2] + 0.02)
    pre = tcp - approach * (height - tcp[2]) / -approach[2]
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


def tool_yaws(kind: str, rotation: NDArray, world_T_bin: NDArray) -> list:
    """World tool yaws to try: the jaw axis and its flip; suction any (0, pi/2, ...)."""
    if kind != 'parallel_jaw':
        return [0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi]
    axis = world_T_bin[:3, :3] @ rotation[:, 0]
    yaw = math.atan2(axis[1], axis[0])
    return [yaw, yaw + math.pi]


def plan_grasp(kin: YumiKinematics, layout: CellLayout, kind: str, position: ArrayLike,
               orientation: ArrayLike, width: float, q_start: dict | None = None,
               jaw: ParallelJawGripper | None = None) -> GraspPlan:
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

    Raises
    ------
    GraspRefused
        A bad grasp, a limit violated, or no arm reaching the grasp within its limits.
    """
    jaw = jaw or ParallelJawGripper()
    try:
        grasp = check_grasp(kind, position, orientation, width, None, (), jaw)
    except ValueError as exc:
        raise GraspRefused(str(exc)) from None
    pts_bin = grasp_points(grasp.kind, grasp.position, grasp.rotation, layout, jaw)
    pre, tcp, lifted = transform_points(kin.world_T_bin, np.array(pts_bin))
    mid_base = transform_points(invert_transform(kin.world_T_base), tcp[None])[0]
    reasons = []
    for arm in _arm_order(layout, mid_base):
        q0 = kin.home(arm) if not q_start or arm not in q_start else np.asarray(q_start[arm])
        for yaw in tool_yaws(grasp.kind, grasp.rotation, kin.world_T_bin):
            try:
                return _plan_arm(kin, layout, arm, yaw, (pre, tcp, lifted), q0, grasp)
            except IkError as exc:
                reasons.append(str(exc))
            finally:
                kin.set_arm(arm, kin.home(arm))
    raise GraspRefused('grasp is not reachable: ' + '; '.join(dict.fromkeys(reasons)))


def _plan_arm(kin: YumiKinematics, layout: CellLayout, arm: str, yaw: float, points,
              q_start: NDArray, grasp) -> GraspPlan:
    pre, tcp, lifted = points
    joint_speed = kin.speed * layout.joint_speed_scale
    speed = min(layout.approach_speed, layout.max_push_speed)
    approach = kin.follow_line(arm, pre, tcp, yaw, kin.ready(arm))
    lift = kin.follow_line(arm, tcp, lifted, yaw, approach.q[-1])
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


__all__ = ['GraspPlan', 'GraspRefused', 'LIFT_HEIGHT', 'MAX_TILT_DEG', 'plan_grasp']
