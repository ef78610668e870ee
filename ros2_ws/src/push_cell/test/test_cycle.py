"""push_cell.cycle: counters, stop rules, grasp choice, did the push move anything."""

import numpy as np
from push_cell.cycle import (best_grasp_index, CycleCounters, push_contact_points,
                             scene_moved, stop_reason)
import pytest


def test_counters_picks_per_action_and_consecutive_failures():
    c = CycleCounters()
    assert c.picks_per_action == 0.0
    c.record_grasp(False)
    c.record_push(True, moved=True)
    assert c.consecutive_failures == 1  # an executed push neither fails nor resets
    c.record_push(True, moved=False)    # moved nothing: the same push would come again
    assert (c.failures, c.consecutive_failures) == (1, 2)
    c.record_push(False)
    assert (c.pushes, c.pushes_without_motion, c.failures, c.consecutive_failures) == (2, 1, 2, 3)
    c.record_grasp(True)
    assert (c.actions, c.picks, c.grasp_failures, c.consecutive_failures) == (5, 1, 1, 0)
    assert c.picks_per_action == pytest.approx(0.2)


def test_stop_reasons_in_order():
    c = CycleCounters()
    assert stop_reason(c, 0, 10, 3) == 'bin clear'
    assert stop_reason(c, 4, 10, 3) is None
    for _ in range(3):
        c.record_grasp(False)
    assert stop_reason(c, 4, 10, 3).startswith('3 consecutive failures')
    assert stop_reason(c, 4, 3, 3).startswith('3 actions (max_actions 3)')


def test_best_grasp_is_the_first_of_the_highest():
    assert best_grasp_index([0.2, 0.9, 0.9, 0.1]) == 1
    with pytest.raises(ValueError, match='expected at least one grasp'):
        best_grasp_index([])
    with pytest.raises(ValueError, match='expected finite grasp qualities'):
        best_grasp_index([0.2, float('nan')])


def test_scene_moved():
    before = np.array([[0.0, 0.0, 0.02], [0.1, 0.0, 0.02], [-0.1, 0.05, 0.03]])
    jitter = before[[2, 0, 1]] + 0.002  # same objects, another order, 3.5 mm jitter
    assert not scene_moved(before, jitter, 0.005)
    moved = before.copy()
    moved[1, 0] += 0.02
    assert scene_moved(before, moved, 0.005)
    assert scene_moved(before, before[:2], 0.005)  # an object merged or left the view
    assert not scene_moved(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(ValueError, match=r'expected centroids after of shape \(n, 3\)'):
        scene_moved(before, np.zeros((3, 2)))


def test_cycle_health_levels():
    """OK while idle or fed, WARN after a failed action until one succeeds, STALE only
    while the running cycle waits for a scene longer than stale_after."""
    from push_cell.cycle import cycle_health, cycle_monitor
    from push_core.health import OK, STALE, WARN
    health = cycle_monitor()
    health.start(0)
    idle = cycle_health(health.report(10**12), 'idle', None, 5.0)
    assert (idle.level, idle.message) == (OK, 'cycle idle')
    assert dict(idle.values)['stale after (s)'] == '5' and dict(idle.values)['state'] == 'idle'
    assert cycle_health(health.report(10**12), 'running', 4.9, 5.0).level == OK
    assert cycle_health(health.report(10**12), 'running', None, 5.0).level == OK
    stale = cycle_health(health.report(10**12), 'running', 5.5, 5.0)
    assert stale.level == STALE and 'no scene for 5.5 s' in stale.message
    assert cycle_health(health.report(10**12), 'stopped', 50.0, 5.0).level == OK
    for k in range(5):
        health.input(k * 200_000_000, k * 200_000_000)
    health.processed(3.0, 10**9, 'push failed: joint states stale')
    warn = cycle_health(health.report(10**9), 'running', None, 5.0)
    assert warn.level == WARN and warn.message == 'last action failed: push failed: joint ' \
        'states stale'
    values = dict(warn.values)
    assert values['scene rate (Hz)'] == '5.00' and values['scenes received'] == '5'
    assert values['refused'] == '1' and values['last processing time (ms)'] == '3000.0'
    health.processed(2.0, 2 * 10**9)
    assert cycle_health(health.report(2 * 10**9), 'running', None, 5.0).level == OK


def test_cycle_health_reports_every_degraded_state_and_a_fault_as_error():
    from push_cell.cycle import cycle_health, cycle_monitor
    from push_core.health import ERROR, STALE, WARN
    health = cycle_monitor()
    health.start(0)
    report = health.report(10**9)
    degraded = ['waiting on planner_node: not heard for 2.1 s during /plan_push',
                '4 frames rejected by segmentation_node this run']
    warn = cycle_health(report, 'running', None, 5.0, degraded)
    assert warn.level == WARN and warn.message == 'degraded: ' + '; '.join(degraded)
    assert dict(warn.values)['degraded'] == '; '.join(degraded)
    assert dict(cycle_health(report, 'running', None, 5.0).values)['degraded'] == 'none'
    stale = cycle_health(report, 'running', 6.0, 5.0, degraded)
    assert stale.level == STALE and dict(stale.values)['degraded'] == '; '.join(degraded)
    error = cycle_health(report, 'stopped', None, 5.0, degraded, 'driver_node lost')
    assert (error.level, error.message) == (ERROR, 'cycle stopped: driver_node lost')
    # A fault is ERROR only while stopped by it: a new run clears it (the node passes None).
    assert cycle_health(report, 'running', None, 5.0, (), 'old').level != ERROR


def test_push_contact_points_counts_the_points_in_the_swept_pusher():
    """A 20 x 20 x 50 mm pusher at 15 mm from (0, 0) to (0.1, 0) sweeps x in
    [-0.01, 0.11], |y| <= 0.01, above z 0.015; the direction does not matter."""
    size = (0.02, 0.02, 0.05)
    points = np.array([
        [0.05, 0.0, 0.03],     # on the path
        [0.105, 0.009, 0.02],  # inside, near the far corner
        [-0.009, 0.0, 0.1],    # behind the start by less than half the depth; above the top
        [0.05, 0.011, 0.03],   # beside the path
        [0.05, 0.0, 0.01],     # below the jaw tips: passed over
        [0.12, 0.0, 0.03],     # past the end
    ])
    start, end = (0.0, 0.0, 0.015), (0.1, 0.0, 0.015)
    assert push_contact_points(points, start, end, size) == 3
    turned = points[:, [1, 0, 2]] * [-1.0, 1.0, 1.0]    # the same, rotated by 90 degrees
    assert push_contact_points(turned, (0.0, 0.0, 0.015), (0.0, 0.1, 0.015), size) == 3
    assert push_contact_points(np.zeros((0, 3)), start, end, size) == 0
    with pytest.raises(ValueError, match='expected finite target points'):
        push_contact_points([[np.nan, 0.0, 0.0]], start, end, size)
    with pytest.raises(ValueError, match='expected finite 3-vectors start and end'):
        push_contact_points(points, (0.0, 0.0), end, size)
    with pytest.raises(ValueError, match='expected pusher_size'):
        push_contact_points(points, start, end, (0.02, 0.0, 0.05))
