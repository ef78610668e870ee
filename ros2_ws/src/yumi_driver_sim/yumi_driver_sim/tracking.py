"""Did the arm arrive? Following a controller trajectory on /joint_states (no rclpy).

:class:`JointStateBuffer` keeps the latest position of each joint with the time it
was received; :class:`TrajectoryTracker` compares them with the trajectory at every
check and says ``running``, ``arrived`` or ``fault`` (with the joint and the reason):

- arrived: every joint of the moving arm within ``goal`` of the final point, at or
  after the trajectory's duration and at most ``goal_time_slack`` later;
- fault: a joint state older than ``state_timeout``; during the motion a joint more
  than ``path`` from where the trajectory says it should have been when that state
  was received; or no arrival in time.

:func:`outcome_from_action_result` reads a control_msgs FollowJointTrajectory result.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray
from yumi_driver_sim.trajectory import ControllerTrajectory

RUNNING, ARRIVED, FAULT = 'running', 'arrived', 'fault'


class JointStateBuffer:
    """Latest position, receipt time and sample time (seconds) per joint name.

    The sample time is the message's header stamp (the broadcaster's clock, the same
    ROS time as the driver's on one cell PC) or, when the stamp is zero, the receipt.
    """

    def __init__(self):
        self._position = {}
        self._time = {}
        self._sampled = {}

    def update(self, names, positions, now: float, stamp: Optional[float] = None) -> None:
        """Record one JointState message (names and positions of equal length)."""
        sampled = float(stamp) if stamp else float(now)
        for name, position in zip(names, positions):
            self._position[name] = float(position)
            self._time[name] = float(now)
            self._sampled[name] = sampled

    def sample_times(self, names) -> NDArray[np.float64]:
        """(m,) when each joint's latest position was sampled, NaN if never received."""
        return np.array([self._sampled.get(n, np.nan) for n in names], dtype=np.float64)

    def positions(self, names) -> NDArray[np.float64]:
        """(m,) latest positions, NaN for a joint never received."""
        return np.array([self._position.get(n, np.nan) for n in names], dtype=np.float64)

    def ages(self, names, now: float) -> NDArray[np.float64]:
        """(m,) seconds since each joint was last received, inf if never."""
        return np.array([now - self._time[n] if n in self._time else np.inf for n in names],
                        dtype=np.float64)

    def check_fresh(self, names, now: float, timeout: float, topic: str) -> NDArray:
        """(m,) positions of ``names`` if all were received within ``timeout``.

        Raises
        ------
        ValueError
            Naming the first joint missing or stale.
        """
        ages = self.ages(names, now)
        bad = np.flatnonzero(~(ages <= timeout))
        if len(bad):
            name, age = names[bad[0]], ages[bad[0]]
            what = 'never received' if np.isinf(age) else f'last received {age:.2f} s ago'
            raise ValueError(f'joint states of {name} on {topic} {what} (joint_state_timeout '
                             f'{timeout} s): refusing to move from an unknown configuration')
        positions = self.positions(names)
        broken = np.flatnonzero(~np.isfinite(positions))
        if len(broken):
            raise ValueError(f'joint states of {names[broken[0]]} on {topic} read '
                             f'{positions[broken[0]]}: refusing to move from an unknown '
                             'configuration')
        return positions


@dataclass(frozen=True)
class Tolerances:
    """What counts as arrived and what as a fault (radians, seconds)."""

    goal: float = 0.01
    path: float = 0.2
    goal_time_slack: float = 1.0
    state_timeout: float = 0.2


@dataclass(frozen=True)
class TrackStatus:
    """One check: ``state`` is RUNNING, ARRIVED or FAULT; ``message`` says why."""

    state: str
    message: str = ''
    joint: str = ''
    elapsed: float = 0.0


class TrajectoryTracker:
    """Checks /joint_states against a trajectory sent at time ``t_sent``.

    Parameters
    ----------
    trajectory : ControllerTrajectory
    tolerances : Tolerances
    t_sent : float
        When the trajectory was sent, on the clock of the ``now`` passed to
        :meth:`step`.
    """

    def __init__(self, trajectory: ControllerTrajectory, tolerances: Tolerances,
                 t_sent: float):
        self.trajectory = trajectory
        self.tolerances = tolerances
        self.t_sent = float(t_sent)
        self.max_error = 0.0

    @property
    def deadline(self) -> float:
        """Latest time (same clock as ``t_sent``) the arm may arrive."""
        return self.t_sent + self.trajectory.duration + self.tolerances.goal_time_slack

    def step(self, now: float, positions: NDArray, ages: NDArray,
             sample_times: Optional[NDArray] = None) -> TrackStatus:
        """Check the latest joint states of every controller joint.

        ``ages`` (seconds since received) decide staleness; ``sample_times`` (when the
        positions were measured, default ``now - ages``) where on the trajectory each
        joint should have been.
        """
        traj, tol = self.trajectory, self.tolerances
        names = traj.joint_names
        elapsed = float(now - self.t_sent)
        ages = np.asarray(ages, dtype=np.float64)
        stale = np.flatnonzero(~(ages <= tol.state_timeout))
        if len(stale):
            j = stale[np.argmax(np.where(np.isinf(ages[stale]), 1e9, ages[stale]))]
            return TrackStatus(FAULT, f'joint states stale: {names[j]} not received for '
                                      f'{ages[j]:.2f} s (joint_state_timeout '
                                      f'{tol.state_timeout} s) {elapsed:.2f} s into the motion',
                               names[j], elapsed)
        positions = np.asarray(positions, dtype=np.float64)
        broken = np.flatnonzero(~np.isfinite(positions))
        if len(broken):     # NaN compares false with every tolerance: a fault by name
            j = int(broken[0])
            return TrackStatus(FAULT, f'joint states not finite: {names[j]} reads '
                                      f'{positions[j]} {elapsed:.2f} s into the motion',
                               names[j], elapsed)
        if elapsed <= traj.duration:
            # Each joint against where it should have been when it was measured, so
            # transport and the delay of this check do not count as tracking error.
            sampled = now - ages if sample_times is None else np.asarray(sample_times)
            error = np.abs(positions - traj.desired_per_joint(sampled - self.t_sent))
            self.max_error = max(self.max_error, float(np.max(error)))
            j = int(np.argmax(error))
            if error[j] > tol.path:
                return TrackStatus(FAULT, f'tracking error {error[j]:.3f} rad on {names[j]} '
                                          f'exceeds path_tolerance {tol.path} rad '
                                          f'{elapsed:.2f} s into the motion', names[j], elapsed)
            return TrackStatus(RUNNING, elapsed=elapsed)
        off = np.where(traj.moving, np.abs(positions - traj.final), 0.0)
        j = int(np.argmax(off))
        if off[j] <= tol.goal:
            return TrackStatus(ARRIVED, f'arrived {elapsed - traj.duration:.2f} s after the '
                                        f'trajectory end (every moving joint within '
                                        f'{tol.goal} rad; largest tracking error '
                                        f'{self.max_error:.3f} rad)', elapsed=elapsed)
        if now > self.deadline:
            return TrackStatus(FAULT, f'did not arrive: {names[j]} is {off[j]:.3f} rad from '
                                      f'the goal {elapsed - traj.duration:.2f} s after the '
                                      f'trajectory end (goal_tolerance {tol.goal} rad, '
                                      f'goal_time_slack {tol.goal_time_slack} s)',
                               names[j], elapsed)
        return TrackStatus(RUNNING, elapsed=elapsed)


# control_msgs/action/FollowJointTrajectory result codes (ros-controls/control_msgs,
# identical on jazzy, humble and master) and action_msgs/msg/GoalStatus values.
FOLLOW_ERROR_CODES = {
    0: 'SUCCESSFUL', -1: 'INVALID_GOAL', -2: 'INVALID_JOINTS', -3: 'OLD_HEADER_TIMESTAMP',
    -4: 'PATH_TOLERANCE_VIOLATED', -5: 'GOAL_TOLERANCE_VIOLATED',
}
GOAL_STATUS = {0: 'UNKNOWN', 1: 'ACCEPTED', 2: 'EXECUTING', 3: 'CANCELING', 4: 'SUCCEEDED',
               5: 'CANCELED', 6: 'ABORTED'}
STATUS_SUCCEEDED = 4


def goal_tolerances(trajectory: ControllerTrajectory,
                    tolerances: Tolerances) -> tuple[list, list]:
    """(path, goal) [(joint name, position tolerance)] for a FollowJointTrajectory goal.

    The controller checks the same bounds as :class:`TrajectoryTracker`: the path
    tolerance on every controller joint, the goal tolerance on the moving arm's.
    """
    names = trajectory.joint_names
    path = [(n, float(tolerances.path)) for n in names]
    goal = [(n, float(tolerances.goal)) for n, m in zip(names, trajectory.moving) if m]
    return path, goal


def outcome_from_action_result(accepted: bool, status: Optional[int] = None,
                               error_code: Optional[int] = None,
                               error_string: str = '') -> tuple[bool, str]:
    """(ok, message) of a FollowJointTrajectory goal's answer.

    ``ok`` is true only for an accepted goal that SUCCEEDED with ``error_code``
    SUCCESSFUL (0); the message names the status, the code and the controller's text.
    Arrival is still decided on /joint_states (:class:`TrajectoryTracker`).
    """
    if not accepted:
        return False, 'follow_joint_trajectory goal rejected by the controller'
    code = FOLLOW_ERROR_CODES.get(error_code, str(error_code))
    name = GOAL_STATUS.get(status, str(status))
    text = f': {error_string}' if error_string else ''
    if status == STATUS_SUCCEEDED and error_code == 0:
        return True, f'follow_joint_trajectory {name} ({code}){text}'
    return False, f'follow_joint_trajectory {name}, error_code {code}{text}'
