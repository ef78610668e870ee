"""Controller trajectories of the real YuMi: all controller joints, one arm moving.

abb_ros2's YuMi bring-up runs one ``joint_trajectory_controller`` for both arms with
``allow_partial_joints_goal: false`` (ros2_controllers, Jazzy): a trajectory that does
not name every controller joint is rejected, and an empty one too ("Empty trajectory
received."). So every trajectory here names all of ``joint_names``, the arm that does
not push is held where ``/joint_states`` last put it, and a hold is one point at the
current positions (what the controller's own ``set_hold_position`` sends).

No rclpy here; :mod:`yumi_driver_sim.conversions` turns these into messages.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from yumi_motion.push_motion import PushPlan, PushRefused
from yumi_motion.yumi import ARMS, CHAIN_ORDER, joint_name, YumiKinematics

#: Relative margin on the joint speed limits for the check of what is sent.
SPEED_MARGIN = 1.001


@dataclass(frozen=True)
class ControllerTrajectory:
    """A timed path of every controller joint, starting at the state it was sent from.

    Attributes
    ----------
    joint_names : tuple of m str
        In the controller's order.
    start : (m,) float64
        Positions when sent (the controller interpolates from its actual state).
    positions : (n, m) float64
        Waypoints, radians.
    times : (n,) float64
        Seconds from sending, strictly increasing, > 0 (or one point at 0: a hold).
    moving : (m,) bool
        The joints of the arm that pushes (the rest hold ``start``).
    """

    joint_names: tuple
    start: NDArray[np.float64]
    positions: NDArray[np.float64]
    times: NDArray[np.float64]
    moving: NDArray[np.bool_]

    @property
    def duration(self) -> float:
        """Seconds from sending to the last waypoint."""
        return float(self.times[-1])

    @property
    def final(self) -> NDArray[np.float64]:
        """(m,) the last waypoint."""
        return self.positions[-1]

    def desired(self, t: float) -> NDArray[np.float64]:
        """(m,) positions at ``t`` seconds after sending, linear between waypoints.

        ros2_controllers' JTC interpolates position-only waypoints linearly, from the
        state at the start to the first point, and holds the last one.
        """
        times = np.concatenate([[0.0], self.times])
        path = np.vstack([self.start[None], self.positions])
        if t >= times[-1]:
            return path[-1].copy()
        k = max(int(np.searchsorted(times, t, side='right')) - 1, 0)
        span = times[k + 1] - times[k]
        s = 0.0 if span <= 0 else (t - times[k]) / span
        return path[k] + min(max(s, 0.0), 1.0) * (path[k + 1] - path[k])

    def desired_per_joint(self, t: ArrayLike) -> NDArray[np.float64]:
        """(m,) joint j's desired position at ``t[j]`` seconds after sending."""
        t = np.asarray(t, dtype=np.float64).reshape(len(self.joint_names))
        times = np.concatenate([[0.0], self.times])
        path = np.vstack([self.start[None], self.positions])
        return np.array([np.interp(t[j], times, path[:, j]) for j in range(len(t))])


def controller_columns(joint_names, arm: str, prefix: str = '') -> list:
    """Columns of ``joint_names`` holding ``arm``'s joints in chain order.

    Raises
    ------
    PushRefused
        If a joint of the arm is not a controller joint (it could not be moved).
    """
    names = list(joint_names)
    wanted = [joint_name(arm, n, prefix) for n in CHAIN_ORDER]
    missing = [n for n in wanted if n not in names]
    if missing:
        raise PushRefused(f'controller_joints {names} lack {missing}: the controller '
                          f'cannot move the {arm} arm')
    return [names.index(n) for n in wanted]


def arm_positions(joint_names, positions: ArrayLike, prefix: str = '') -> dict:
    """Arm -> (7,) chain-order positions, for each arm all of whose joints are listed."""
    q = np.asarray(positions, dtype=np.float64)
    names = list(joint_names)
    out = {}
    for arm in ARMS:
        wanted = [joint_name(arm, n, prefix) for n in CHAIN_ORDER]
        if all(n in names for n in wanted):
            out[arm] = q[[names.index(n) for n in wanted]]
    return out


def trajectory_from_plan(plan: PushPlan, joint_names, start: ArrayLike, prefix: str = '',
                         start_delay: float = 0.5) -> ControllerTrajectory:
    """The plan as a trajectory of every controller joint, the other joints held.

    Parameters
    ----------
    plan : PushPlan
        Its first waypoint (the assumed current configuration) is dropped: the
        controller interpolates from the actual state to the next one, which is
        reached ``start_delay`` seconds later than planned.
    joint_names : sequence of m str
    start : (m,) float
        Current positions of the controller joints (held for the joints not moving).
    """
    start = np.asarray(start, dtype=np.float64).reshape(len(joint_names))
    cols = controller_columns(joint_names, plan.arm, prefix)
    positions = np.repeat(start[None], len(plan.q) - 1, axis=0)
    positions[:, cols] = plan.q[1:]
    moving = np.zeros(len(joint_names), dtype=bool)
    moving[cols] = True
    return ControllerTrajectory(tuple(joint_names), start, positions,
                                np.asarray(plan.t[1:], dtype=np.float64) + start_delay,
                                moving)


def hold_trajectory(joint_names, positions: ArrayLike) -> ControllerTrajectory:
    """One point at ``positions`` at time 0: keep every joint where it is now."""
    q = np.asarray(positions, dtype=np.float64).reshape(len(joint_names))
    return ControllerTrajectory(tuple(joint_names), q, q[None].copy(), np.zeros(1),
                                np.zeros(len(joint_names), dtype=bool))


def check_trajectory_limits(traj: ControllerTrajectory, kin: YumiKinematics,
                            prefix: str = '', speed_margin: float = SPEED_MARGIN) -> None:
    """Refuse a trajectory whose YuMi joints leave their position or speed limits.

    The speeds include the first segment, from ``start`` to the first waypoint.

    Raises
    ------
    PushRefused
        Naming the first joint out of its limits.
    """
    path = np.vstack([traj.start[None], traj.positions])
    times = np.concatenate([[0.0], traj.times])
    dt = np.diff(times)
    if np.any(dt <= 0):
        raise PushRefused('expected strictly increasing waypoint times')
    for arm in ARMS:
        try:
            cols = controller_columns(traj.joint_names, arm, prefix)
        except PushRefused:
            continue
        q = path[:, cols]
        low, high = np.flatnonzero(np.any(q < kin.lower, axis=0)), \
            np.flatnonzero(np.any(q > kin.upper, axis=0))
        for bad in (low, high):
            if len(bad):
                raise PushRefused(f'{traj.joint_names[cols[bad[0]]]} leaves its position '
                                  f'limits [{kin.lower[bad[0]]:.3f}, {kin.upper[bad[0]]:.3f}]'
                                  ' rad')
        dq = np.abs(np.diff(q, axis=0)) / dt[:, None]
        fast = np.flatnonzero(np.any(dq > kin.speed * speed_margin, axis=0))
        if len(fast):
            j = fast[0]
            raise PushRefused(f'{traj.joint_names[cols[j]]} would move at '
                              f'{dq[:, j].max():.3f} rad/s, above its limit '
                              f'{kin.speed[j]:.3f} rad/s')


def retime_for_velocity(traj: ControllerTrajectory, max_velocity: float,
                        speed_override: float = 1.0) -> ControllerTrajectory:
    """``traj`` slowed so that no joint moves faster than ``max_velocity * speed_override``.

    Each segment (the first from ``start``) lasts at least ``max |dq| / max_velocity``,
    then every segment is stretched by ``1 / speed_override``; the path is unchanged.

    Parameters
    ----------
    max_velocity : float
        rad/s, every joint (abb_ros2's sample RAPID bounds EGM's speed this way).
    speed_override : float
        In (0, 1]: the run-time fraction of every speed.
    """
    if not (np.isfinite(max_velocity) and max_velocity > 0):
        raise ValueError(f'expected max_joint_velocity > 0 rad/s, got {max_velocity}')
    if not (np.isfinite(speed_override) and 0 < speed_override <= 1):
        raise ValueError(f'expected speed_override in (0, 1], got {speed_override}')
    if len(traj.times) == 1 and traj.times[0] == 0:
        return traj  # a hold
    path = np.vstack([traj.start[None], traj.positions])
    dt = np.diff(np.concatenate([[0.0], traj.times]))
    needed = np.max(np.abs(np.diff(path, axis=0)), axis=1) / max_velocity
    times = np.cumsum(np.maximum(dt, needed) / speed_override)
    return ControllerTrajectory(traj.joint_names, traj.start, traj.positions, times,
                                traj.moving)


def check_velocity_limit(traj: ControllerTrajectory, max_velocity: float) -> None:
    """Refuse a trajectory in which any controller joint exceeds ``max_velocity`` rad/s.

    Raises
    ------
    PushRefused
        Naming the joint, its speed and the limit.
    """
    path = np.vstack([traj.start[None], traj.positions])
    dt = np.diff(np.concatenate([[0.0], traj.times]))
    if len(dt) == 1 and dt[0] == 0:
        return
    dq = np.abs(np.diff(path, axis=0)) / dt[:, None]
    worst = np.unravel_index(int(np.argmax(dq)), dq.shape)
    if dq[worst] > max_velocity * SPEED_MARGIN:
        raise PushRefused(f'{traj.joint_names[worst[1]]} would move at {dq[worst]:.3f} rad/s, '
                          f'above max_joint_velocity {max_velocity:.3f} rad/s')
