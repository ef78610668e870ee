"""A linear push as a timed joint-space path of one YuMi arm, checked before moving.

A push (start, end at the same height, bin frame) becomes: a joint move from the
arm's current configuration to the approach point above the start, a vertical
Cartesian descent to the start, the Cartesian push, a vertical retract, a joint move
back home. Every Cartesian waypoint is solved by IK and verified by FK; every check
(:func:`check_push`, reachability, joint limits, joint continuity) runs before
anything moves, and a violation raises :class:`PushRefused` with the reason.
"""

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import check_point, invert_transform, transform_points
from yumi_motion.cell_layout import CellLayout
from yumi_motion.yumi import IkError, YumiKinematics

PHASES = ('move', 'descend', 'push', 'retract', 'home')
HEIGHT_TOL = 1e-4
#: Slack of the workspace test (m): a push planned exactly to the bound may land a few
#: ulps past it.
WORKSPACE_TOLERANCE = 1e-6


class PushRefused(ValueError):
    """A push that violates a limit or cannot be executed; nothing was moved."""


@dataclass
class PushPlan:
    """Timed joint-space path of one arm.

    Attributes
    ----------
    arm : str
    q : (n, 7) float64
        Joint positions, chain order (ABB 1, 2, 7, 3, 4, 5, 6), radians.
    t : (n,) float64
        Time from start of each waypoint, seconds, strictly increasing.
    tcp_bin : (n, 3) float64
        FK fingertip positions in the bin frame (NaN for the first waypoint, the
        arm's configuration before the push).
    phase : (n,) int
        Index into :data:`PHASES`.
    start, end : (3,) float64
        The push, bin frame.
    """

    arm: str
    q: NDArray[np.float64]
    t: NDArray[np.float64]
    tcp_bin: NDArray[np.float64]
    phase: NDArray[np.int64]
    start: NDArray[np.float64]
    end: NDArray[np.float64]

    def push_indices(self) -> NDArray[np.int64]:
        """Indices of the push-phase waypoints."""
        return np.flatnonzero(self.phase == PHASES.index('push'))


def check_push(start: ArrayLike, end: ArrayLike, layout: CellLayout,
               speed: float | None = None) -> tuple[NDArray, NDArray, float]:
    """Validate a push against the layout's hard limits.

    Returns
    -------
    start, end : (3,) float64
        Bin frame, metres.
    speed : float
        The push speed to use, m/s.

    Raises
    ------
    PushRefused
        On non-finite points, a height change, a push below the floor or outside
        the allowed heights, a point outside the workspace, a push that is too short
        or too long, or a speed above the limit.
    """
    try:
        start = check_point(start, 'push start')
        end = check_point(end, 'push end')
    except ValueError as exc:
        raise PushRefused(str(exc)) from None
    if abs(start[2] - end[2]) > HEIGHT_TOL:
        raise PushRefused(f'expected start and end at the same height, got z = '
                          f'{start[2]:.4f} and {end[2]:.4f}')
    z = start[2]
    if z < 0.0:
        raise PushRefused(f'push height {z:.4f} m is below the bin floor')
    if not layout.min_push_height <= z <= layout.max_push_height:
        raise PushRefused(f'expected push height in [{layout.min_push_height}, '
                          f'{layout.max_push_height}] m, got {z:.4f}')
    lo = np.asarray(layout.workspace_min) - WORKSPACE_TOLERANCE
    hi = np.asarray(layout.workspace_max) + WORKSPACE_TOLERANCE
    for name, point in (('start', start), ('end', end)):
        if np.any(point < lo) or np.any(point > hi):
            raise PushRefused(f'push {name} {np.round(point, 4).tolist()} is outside the '
                              f'workspace {list(lo)}..{list(hi)}')
    length = float(np.linalg.norm(end - start))
    if not 0.001 <= length <= layout.max_push_length:
        raise PushRefused(f'expected push length in [0.001, {layout.max_push_length}] m, '
                          f'got {length:.4f}')
    speed = layout.push_speed if speed is None or speed == 0 else float(speed)
    if not 0 < speed <= layout.max_push_speed:
        raise PushRefused(f'expected push speed in (0, {layout.max_push_speed}] m/s, '
                          f'got {speed}')
    return start, end, speed


def _arm_order(layout: CellLayout, mid_base: NDArray) -> list:
    if layout.arm != 'auto':
        return [layout.arm]
    return ['left', 'right'] if mid_base[1] >= 0 else ['right', 'left']


def _segment_times(q: NDArray, points: NDArray, speed: float, joint_speed: NDArray,
                   t0: float) -> NDArray:
    """Waypoint times: the slower of the Cartesian speed and the joint speed limits."""
    dq = np.abs(np.diff(q, axis=0))
    dx = np.linalg.norm(np.diff(points, axis=0), axis=1)
    dt = np.maximum(dx / speed, np.max(dq / joint_speed, axis=1))
    return t0 + np.concatenate([[0.0], np.cumsum(np.maximum(dt, 1e-3))])


def _joint_move(q0: NDArray, q1: NDArray, joint_speed: NDArray, t0: float,
                dt: float = 0.1) -> tuple[NDArray, NDArray]:
    """Linear joint interpolation q0 -> q1 (excluding q0) at the joint speed limits."""
    duration = max(float(np.max(np.abs(q1 - q0) / joint_speed)), dt)
    n = max(1, int(math.ceil(duration / dt)))
    s = np.arange(1, n + 1) / n
    return q0 + s[:, None] * (q1 - q0), t0 + s * duration


def _check_transit(kin: YumiKinematics, layout: CellLayout, arm: str,
                   q_path: NDArray, floor: float | None = None) -> NDArray:
    """FK fingertip positions (world frame) of a joint move, kept above the bin.

    The joint moves to and from the approach point are not Cartesian; every
    waypoint's fingertip must stay at least ``floor`` (default ``min_transit_height``)
    above the bin floor so the move cannot sweep through the heap or the walls.

    Raises
    ------
    IkError
        If a waypoint dips below the transit height.
    """
    floor = layout.min_transit_height if floor is None else floor
    tcp = np.array([kin.fk(arm, q)[0] for q in q_path])
    z_bin = transform_points(invert_transform(kin.world_T_bin), tcp)[:, 2]
    low = np.flatnonzero(z_bin < floor - 1e-3)
    if len(low):
        raise IkError(f'{arm} arm joint move dips to {z_bin[low].min():.3f} m above the '
                      f'floor (transit height {floor:.3f} m)')
    return tcp


def _transit(kin: YumiKinematics, layout: CellLayout, arm: str, q0: NDArray, q1: NDArray,
             joint_speed: NDArray, t0: float,
             floor: float | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """Joint move q0 -> q1 above the bin (fingertip above ``floor``, default
    ``min_transit_height``): direct, or via the READY pose if that dips."""
    q, t = _joint_move(q0, q1, joint_speed, t0)
    try:
        return q, t, _check_transit(kin, layout, arm, q, floor)
    except IkError:
        q_a, t_a = _joint_move(q0, kin.ready(arm), joint_speed, t0)
        q_b, t_b = _joint_move(kin.ready(arm), q1, joint_speed, t_a[-1])
        q = np.concatenate([q_a, q_b])
        return q, np.concatenate([t_a, t_b]), _check_transit(kin, layout, arm, q, floor)


def _plan_arm(kin: YumiKinematics, layout: CellLayout, arm: str, yaw: float,
              pts_world: dict, speed: float, q_start: NDArray) -> PushPlan:
    joint_speed = kin.speed * layout.joint_speed_scale
    approach_speed = min(layout.approach_speed, layout.max_push_speed)
    descend = kin.follow_line(arm, pts_world['above_start'], pts_world['start'], yaw,
                              kin.ready(arm))
    push = kin.follow_line(arm, pts_world['start'], pts_world['end'], yaw, descend.q[-1])
    retract = kin.follow_line(arm, pts_world['end'], pts_world['above_end'], yaw, push.q[-1])
    qs, ts, phases, tcps = [q_start[None]], [np.array([0.0])], [[0]], [np.full((1, 3), np.nan)]
    q_move, t_move, tcp_move = _transit(kin, layout, arm, q_start, descend.q[0], joint_speed, 0.0)
    qs.append(q_move)
    ts.append(t_move)
    phases.append([0] * len(q_move))
    tcps.append(tcp_move)
    t_end = t_move[-1]
    for name, path, v in (('descend', descend, approach_speed), ('push', push, speed),
                          ('retract', retract, approach_speed)):
        times = _segment_times(path.q, path.tcp, v, joint_speed, t_end)
        # The first waypoint of each segment repeats the last of the previous one.
        qs.append(path.q[1:])
        ts.append(times[1:])
        phases.append([PHASES.index(name)] * (len(path.q) - 1))
        tcps.append(path.tcp[1:])
        t_end = times[-1]
    q_home, t_home, tcp_home = _transit(kin, layout, arm, retract.q[-1], kin.home(arm),
                                        joint_speed, t_end)
    qs.append(q_home)
    ts.append(t_home)
    phases.append([PHASES.index('home')] * len(q_home))
    tcps.append(tcp_home)
    q_all = np.concatenate(qs)
    if not kin.within_limits(q_all):
        raise IkError(f'{arm} arm path leaves the joint limits')
    bin_T_world = invert_transform(kin.world_T_bin)
    tcp_all = np.concatenate(tcps)
    valid = np.all(np.isfinite(tcp_all), axis=1)
    tcp_all[valid] = transform_points(bin_T_world, tcp_all[valid])
    return PushPlan(arm=arm, q=q_all, t=np.concatenate(ts), tcp_bin=tcp_all,
                    phase=np.concatenate(phases).astype(np.int64),
                    start=pts_world['start_bin'], end=pts_world['end_bin'])


def plan_push(kin: YumiKinematics, layout: CellLayout, start: ArrayLike, end: ArrayLike,
              speed: float | None = None, q_start: dict | None = None) -> PushPlan:
    """Plan a push (bin frame) for the first arm and tool yaw that can execute it.

    Parameters
    ----------
    kin : YumiKinematics
        Kinematics whose world frame is ``kin.world_T_bin`` away from the bin frame.
    layout : CellLayout
    start, end : (3,) float
        Push start and end, bin frame, metres, same z.
    speed : float, optional
        Push speed, m/s (default ``layout.push_speed``).
    q_start : dict, optional
        Current joint positions per arm (default: home).

    Raises
    ------
    PushRefused
        If a limit is violated or no arm can follow the path within its limits.
    """
    start, end, speed = check_push(start, end, layout, speed)
    to_world = kin.world_T_bin
    mid_base = transform_points(invert_transform(kin.world_T_base) @ to_world,
                                ((start + end) / 2)[None])[0]
    base_dir = (invert_transform(kin.world_T_base) @ to_world)[:3, :3] @ (end - start)
    heading = math.atan2(base_dir[1], base_dir[0])
    reasons = []
    # A higher approach point is the fallback when the joint move to the lower one
    # would dip towards the heap.
    for height in (layout.approach_height, layout.approach_height + 0.1):
        lift = np.array([0.0, 0.0, height - start[2]])
        pts = {'start_bin': start, 'end_bin': end}
        for name, p in (('start', start), ('end', end), ('above_start', start + lift),
                        ('above_end', end + lift)):
            pts[name] = transform_points(to_world, p[None])[0]
        for arm in _arm_order(layout, mid_base):
            q0 = kin.home(arm) if not q_start or arm not in q_start else np.asarray(q_start[arm])
            for yaw in (heading, heading + math.pi):
                try:
                    # Tool yaw is about the world vertical; the base frame is upright.
                    return _plan_arm(kin, layout, arm, _world_yaw(kin, yaw), pts, speed, q0)
                except IkError as exc:
                    reasons.append(str(exc))
                finally:
                    kin.set_arm(arm, kin.home(arm))
    raise PushRefused('push is not reachable: ' + '; '.join(dict.fromkeys(reasons)))


def _world_yaw(kin: YumiKinematics, base_yaw: float) -> float:
    rot = kin.world_T_base[:3, :3]
    return base_yaw + math.atan2(rot[1, 0], rot[0, 0])
