"""Arrival and faults on /joint_states, and the controller trajectory (no graph)."""

import numpy as np
import pytest

from yumi_driver_sim.tracking import (ARRIVED, FAULT, goal_tolerances, JointStateBuffer,
                                      outcome_from_action_result, RUNNING, Tolerances,
                                      TrajectoryTracker)
from yumi_driver_sim.trajectory import (arm_positions, controller_columns,
                                        ControllerTrajectory, hold_trajectory)
from yumi_motion.push_motion import PushRefused

NAMES = ('a', 'b', 'c')


def ramp(duration=1.0):
    """Joint a moves 0 -> 1 rad in ``duration`` s (after a 0.1 s start), b and c hold."""
    start = np.array([0.0, 0.5, -0.5])
    positions = np.array([[0.0, 0.5, -0.5], [1.0, 0.5, -0.5]])
    return ControllerTrajectory(NAMES, start, positions, np.array([0.1, 0.1 + duration]),
                                np.array([True, False, False]))


def test_desired_interpolates_from_the_start_and_holds_the_end():
    traj = ramp()
    np.testing.assert_allclose(traj.desired(0.0), traj.start)
    np.testing.assert_allclose(traj.desired(0.6), [0.5, 0.5, -0.5])
    np.testing.assert_allclose(traj.desired(5.0), traj.final)
    assert traj.duration == pytest.approx(1.1)


def follow(traj, actual, tol=Tolerances(goal=0.01, path=0.1, goal_time_slack=0.3),
           dt=0.02, until=3.0, ages=lambda t: np.zeros(3)):
    """Step a tracker at ``dt`` with ``actual(t)``; returns the first non-running status."""
    tracker = TrajectoryTracker(traj, tol, t_sent=10.0)
    for t in np.arange(0.0, until, dt):
        status = tracker.step(10.0 + t, actual(t), ages(t))
        if status.state != RUNNING:
            return status, t
    return status, until


def test_an_arm_that_follows_arrives_at_the_end_not_before():
    traj = ramp()
    status, t = follow(traj, traj.desired)
    assert status.state == ARRIVED and 'arrived' in status.message
    assert traj.duration <= t < traj.duration + 0.03


def test_lag_within_the_path_tolerance_arrives_late():
    traj = ramp()
    status, t = follow(traj, lambda t: traj.desired(t - 0.05))
    assert status.state == ARRIVED
    assert traj.duration + 0.05 - 0.021 <= t < traj.duration + 0.08


def test_a_stuck_arm_is_a_tracking_fault_naming_the_joint():
    traj = ramp()
    status, t = follow(traj, lambda t: traj.start)
    assert status.state == FAULT and status.joint == 'a'
    assert 'tracking error' in status.message and 'path_tolerance 0.1' in status.message
    # Desired a passes 0.1 rad at 0.2 s: the fault is the first check after.
    assert 0.2 <= t <= 0.24


def test_lag_beyond_the_path_tolerance_is_a_fault():
    traj = ramp()
    status, t = follow(traj, lambda t: traj.desired(t - 0.2))
    assert status.state == FAULT and status.joint == 'a'
    assert 0.2 <= t <= 0.24


def test_stale_joint_states_are_a_fault_naming_the_oldest_joint():
    traj = ramp()
    tol = Tolerances(goal=0.01, path=0.1, goal_time_slack=0.3, state_timeout=0.2)
    status, t = follow(traj, traj.desired, tol=tol,
                       ages=lambda t: np.array([0.0, max(0.0, t - 0.5), 0.0]))
    assert status.state == FAULT and status.joint == 'b' and 'stale' in status.message
    assert 0.7 < t <= 0.72


def test_a_joint_reading_nan_is_a_fault_at_once_and_is_refused_at_the_start():
    # NaN compares false with every tolerance: it would "run" until the deadline.
    traj = ramp()
    status, t = follow(traj, lambda t: traj.desired(t) + [0.0, np.nan if t > 0.3 else 0.0,
                                                          0.0])
    assert status.state == FAULT and status.joint == 'b'
    assert 'joint states not finite: b reads nan' in status.message
    assert 0.3 < t <= 0.32
    states = JointStateBuffer()
    states.update(['a', 'b'], [1.0, np.nan], now=5.0)
    with pytest.raises(ValueError, match='joint states of b on /js read nan'):
        states.check_fresh(['a', 'b'], 5.1, 0.2, '/js')


def test_no_arrival_by_the_slack_is_a_fault():
    traj = ramp()
    # Tracks within the path tolerance but stops 0.05 rad short of the goal.
    status, t = follow(traj, lambda t: np.minimum(traj.desired(t), [0.95, 1, 1]))
    assert status.state == FAULT and 'did not arrive' in status.message
    assert status.joint == 'a' and '0.050 rad from the goal' in status.message
    assert traj.duration + 0.3 <= t < traj.duration + 0.33


def test_held_joints_do_not_decide_arrival_but_their_tracking_counts():
    traj = ramp()
    status, _ = follow(traj, lambda t: traj.desired(t) + [0.0, 0.05, 0.0])
    assert status.state == ARRIVED
    status, _ = follow(traj, lambda t: traj.desired(t) + [0.0, 0.0, 0.15])
    assert status.state == FAULT and status.joint == 'c'


def test_joint_state_buffer_refuses_missing_and_stale_joints():
    states = JointStateBuffer()
    states.update(['a', 'b'], [1.0, 2.0], now=5.0)
    with pytest.raises(ValueError, match='c on /js never received'):
        states.check_fresh(['a', 'b', 'c'], 5.1, 0.2, '/js')
    with pytest.raises(ValueError, match=r'a on /js last received 0.30 s ago'):
        states.check_fresh(['a', 'b'], 5.3, 0.2, '/js')
    np.testing.assert_array_equal(states.check_fresh(['b', 'a'], 5.1, 0.2, '/js'), [2, 1])
    assert np.isnan(states.positions(['c'])[0]) and np.isinf(states.ages(['c'], 5.0)[0])


def test_hold_keeps_every_joint_where_it_is():
    hold = hold_trajectory(NAMES, [0.1, 0.2, 0.3])
    assert hold.joint_names == NAMES and hold.positions.shape == (1, 3)
    np.testing.assert_array_equal(hold.positions[0], [0.1, 0.2, 0.3])
    assert hold.times.tolist() == [0.0]


def test_controller_columns_and_arm_positions():
    names = [f'robr_joint_{n}' for n in range(1, 8)] + [f'robl_joint_{n}' for n in range(1, 8)]
    cols = controller_columns(names, 'left')
    # Chain order 1, 2, 7, 3, 4, 5, 6 of the left arm, which comes second here.
    assert cols == [7, 8, 13, 9, 10, 11, 12]
    q = np.arange(14.0)
    np.testing.assert_array_equal(arm_positions(names, q)['left'], q[cols])
    with pytest.raises(PushRefused, match=r"lack \['robl_joint_7'\]"):
        controller_columns(names[:13], 'left')
    assert set(arm_positions(names[:13], q[:13])) == {'right'}


@pytest.mark.parametrize('accepted, status, code, text, ok, words', [
    (True, 4, 0, '', True, 'SUCCEEDED (SUCCESSFUL)'),
    (True, 6, -4, 'joint a off', False, 'ABORTED, error_code PATH_TOLERANCE_VIOLATED: joint'),
    (True, 6, -5, '', False, 'GOAL_TOLERANCE_VIOLATED'),
    (True, 4, -2, '', False, 'INVALID_JOINTS'),
    (True, 5, 0, '', False, 'CANCELED'),
    (False, None, None, '', False, 'rejected'),
])
def test_follow_joint_trajectory_results(accepted, status, code, text, ok, words):
    got_ok, message = outcome_from_action_result(accepted, status, code, text)
    assert got_ok is ok and words in message


def test_action_goal_tolerances_match_the_tracker():
    path, goal = goal_tolerances(ramp(), Tolerances(goal=0.02, path=0.3))
    assert path == [('a', 0.3), ('b', 0.3), ('c', 0.3)]
    assert goal == [('a', 0.02)]
