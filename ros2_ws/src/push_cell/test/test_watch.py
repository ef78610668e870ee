"""push_cell.watch: liveness and identity of the nodes the cycle calls (no rclpy)."""

from push_cell.watch import (Degraded, Heard, identity_change, node_of_status, NodeGuard,
                             NodeTrouble, ServerWatch)
import pytest


def test_node_of_a_status_name():
    assert node_of_status('planner_node: /plan_push') == 'planner_node'
    assert node_of_status('driver_node: goals') == 'driver_node'
    assert node_of_status('/ns/x') == 'ns/x'


def test_a_node_is_unknown_alive_then_lost():
    watch = ServerWatch(timeout=1.5)
    assert watch.state('planner_node', 10.0) == 'unknown'
    assert watch.silent_for('planner_node', 10.0) is None
    watch.heard('planner_node', 10.0, 's1')
    assert watch.state('planner_node', 11.5) == 'alive'
    assert watch.state('planner_node', 11.6) == 'lost'
    assert watch.silent_for('planner_node', 12.0) == pytest.approx(2.0)
    with pytest.raises(ValueError, match='expected timeout > 0 s, got 0'):
        ServerWatch(timeout=0)


def test_identity_changes():
    a = Heard(0.0, 's1', 's1/heap 1')
    assert identity_change(a, Heard(1.0, 's1', 's1/heap 1')) is None
    assert identity_change(a, Heard(1.0, 's2', 's2/heap 1')) == 'world'
    assert identity_change(a, Heard(1.0, 's1', 's1/heap 2')) == 'world'
    assert identity_change(Heard(0.0, 's1'), Heard(1.0, 's2')) == 'session'
    assert identity_change(None, a) is None and identity_change(a, None) is None
    assert identity_change(Heard(0.0, ''), Heard(1.0, 's2')) is None


def test_degraded_conditions_stay_visible_for_a_while_after_they_clear():
    d = Degraded(recent=10.0)
    d.set('frames', '3 frames rejected', 0.0)
    d.set('wait:planner_node', 'waiting on planner_node', 0.0)
    assert d.messages(1.0) == ['3 frames rejected', 'waiting on planner_node']
    d.clear('frames', 2.0)
    assert d.messages(3.0) == ['waiting on planner_node',
                               '3 frames rejected (until 1.0 s ago)']
    assert not d.active('frames') and d.active('wait:planner_node')
    d.drop('wait:planner_node')
    assert d.messages(13.0) == []
    d.set('x', 'y', 0.0)
    d.clear_all()
    assert d.messages(0.0) == []


class _Log:
    def __init__(self):
        self.lines = []

    def __call__(self, level, text):
        self.lines.append((level, text))


def _guard(node_wait=5.0):
    watch, degraded, log = ServerWatch(1.5), Degraded(10.0), _Log()
    return NodeGuard(watch, degraded, node_wait, log), watch, degraded, log


def test_a_lost_node_holds_the_cycle_with_warn_then_its_return_releases_it():
    guard, watch, degraded, log = _guard()
    watch.heard('planner_node', 0.0, 's1')
    guard.start_run(['planner_node'])
    assert guard.check('planner_node', 'during /plan_push', 1.0) is False
    assert guard.check('planner_node', 'during /plan_push', 2.0) is True
    assert degraded.messages(2.0) == ['waiting on planner_node: not heard for 2.0 s during '
                                      '/plan_push']
    assert log.lines == [('warning', 'planner_node not heard for 2.0 s during /plan_push: '
                                     'the cycle holds for it (node_wait 5 s)')]
    watch.heard('planner_node', 3.0, 's1')   # the same process: only slow
    assert guard.check('planner_node', 'during /plan_push', 3.1) is False
    assert log.lines[-1] == ('info', 'planner_node is heard again; the cycle goes on')
    assert degraded.messages(3.2)[0].startswith('waiting on planner_node')  # recently


def test_a_restart_loses_what_was_in_flight_a_reset_world_is_fatal():
    guard, watch, _, log = _guard()
    watch.heard('planner_node', 0.0, 's1')
    watch.heard('driver_node', 0.0, 'd1', 'd1/heap 1')
    guard.start_run(['planner_node', 'driver_node'])
    watch.heard('planner_node', 1.0, 's2')
    with pytest.raises(NodeTrouble, match=r'planner_node restarted during /plan_push '
                                          r'\(session s1 -> s2\): what it was doing') as err:
        guard.check('planner_node', 'during /plan_push', 1.0)
    assert not err.value.fatal
    # Nothing in flight: said, not an error; the new identity is the run's from now on.
    watch.heard('planner_node', 2.0, 's3')
    assert guard.check('planner_node', 'before the next step', 2.0, in_flight=False) is False
    assert log.lines[-1][1].endswith('nothing of the cycle was in flight there')
    watch.heard('driver_node', 2.0, 'd2', 'd2/heap 1')
    with pytest.raises(NodeTrouble, match=r'its world was reset \(world d1/heap 1 -> '
                                          r'd2/heap 1\)') as err:
        guard.check('driver_node', 'before the next step', 2.0, in_flight=False)
    assert err.value.fatal
    watch.heard('driver_node', 3.0, 'd2', 'd2/heap 2')
    with pytest.raises(NodeTrouble, match='driver_node loaded another heap during x'):
        guard.check('driver_node', 'during x', 3.0)


def test_a_node_lost_for_node_wait_is_fatal_and_a_never_heard_node_is_not_checked():
    guard, watch, degraded, log = _guard(node_wait=4.0)
    watch.heard('grasp_quality_node', 0.0, 'g1')
    guard.start_run(['grasp_quality_node'])
    assert guard.check('grasp_quality_node', 'before the next step', 3.0) is True
    with pytest.raises(NodeTrouble, match=r'grasp_quality_node lost before the next step: not '
                                          r'heard for 5 s \(node_wait 4 s\)') as err:
        guard.check('grasp_quality_node', 'before the next step', 5.0)
    assert err.value.fatal
    assert guard.check('planner_node', 'during /plan_push', 100.0) is False
    assert guard.check(None, 'anything', 100.0) is False


def test_notice_reports_a_loss_whatever_the_cycle_does():
    guard, watch, degraded, log = _guard()
    watch.heard('planner_node', 0.0, 's1')
    assert guard.notice(['planner_node', 'driver_node'], 1.0) is False
    assert guard.notice(['planner_node'], 1.6) is True
    assert guard.notice(['planner_node'], 1.9) is False   # said once
    assert degraded.messages(1.9) == ['planner_node not heard for 1.9 s']
    watch.heard('planner_node', 2.0, 's1')
    guard.notice(['planner_node'], 2.1)
    assert log.lines == [('warning', 'planner_node not heard for 1.6 s'),
                         ('info', 'planner_node is heard again')]


def test_a_world_loaded_just_before_the_start_is_the_runs_not_a_reset():
    # make demo loads a heap, then starts: a status sent before the start still shows the
    # old world; the run's world is the first one stamped at or after the start.
    guard, watch, _, log = _guard()
    watch.heard('driver_node', 0.0, 'd1', 'd1/heap 1', stamp_ns=100)
    guard.start_run(['driver_node'], after_ns=200)
    assert guard.check('driver_node', 'during x', 0.1) is False
    watch.heard('driver_node', 1.0, 'd1', 'd1/heap 2', stamp_ns=250)
    assert guard.check('driver_node', 'during x', 1.0) is False   # the run's world
    watch.heard('driver_node', 2.0, 'd1', 'd1/heap 3', stamp_ns=350)
    with pytest.raises(NodeTrouble, match=r'its world was reset \(world d1/heap 2 -> '
                                          r'd1/heap 3\)'):
        guard.check('driver_node', 'during x', 2.0)


def test_a_status_sent_before_the_start_and_heard_after_it_is_not_a_reset():
    # make demo loads a heap and starts within a status period: the driver's status of
    # the new world, stamped before the start, reaches the cycle after it (seen in make
    # demo as "driver_node loaded another heap before /execute_grasp").
    guard, watch, _, log = _guard()
    watch.heard('driver_node', 0.0, 'd1', 'd1/heap 1', stamp_ns=100)
    guard.start_run(['driver_node'], after_ns=200)
    watch.heard('driver_node', 0.1, 'd1', 'd1/heap 2', stamp_ns=190)
    assert guard.check('driver_node', 'before /execute_grasp', 0.1) is False
    watch.heard('driver_node', 1.0, 'd1', 'd1/heap 2', stamp_ns=290)
    assert guard.check('driver_node', 'during x', 1.0) is False
    watch.heard('driver_node', 2.0, 'd1', 'd1/heap 3', stamp_ns=390)
    with pytest.raises(NodeTrouble, match=r'its world was reset \(world d1/heap 2 -> '
                                          r'd1/heap 3\)'):
        guard.check('driver_node', 'during x', 2.0)
    # A restart stamped before the start is still a restart.
    guard, watch, _, log = _guard()
    watch.heard('driver_node', 0.0, 'd1', 'd1/heap 1', stamp_ns=100)
    guard.start_run(['driver_node'], after_ns=200)
    watch.heard('driver_node', 0.1, 'd2', 'd2/empty', stamp_ns=190)
    with pytest.raises(NodeTrouble, match=r'restarted .*its world was reset'):
        guard.check('driver_node', 'before /execute_grasp', 0.1)


def test_a_reset_after_the_first_status_since_the_start_is_seen_however_late_checked():
    # Two statuses since the start, the second of another world, both heard before the
    # cycle looks: the run's world is the first one's, so the second is a reset.
    guard, watch, _, log = _guard()
    watch.heard('driver_node', 0.0, 'd1', 'd1/heap 1', stamp_ns=100)
    guard.start_run(['driver_node'], after_ns=250)
    watch.heard('driver_node', 1.0, 'd1', 'd1/heap 1', stamp_ns=300)
    watch.heard('driver_node', 2.0, 'd1', 'd1/heap 2', stamp_ns=400)
    with pytest.raises(NodeTrouble, match=r'its world was reset \(world d1/heap 1 -> '
                                          r'd1/heap 2\)'):
        guard.check('driver_node', 'during x', 2.0)


def test_a_restart_just_after_the_start_is_a_restart():
    # The driver dies before any status after the start reached the cycle and comes back:
    # its first status after the start has a new session, which is a restart.
    guard, watch, _, log = _guard()
    watch.heard('driver_node', 0.0, 'd1', 'd1/heap 2', stamp_ns=100)
    guard.start_run(['driver_node'], after_ns=200)
    watch.heard('driver_node', 6.0, 'd2', 'd2/heap 1', stamp_ns=900)
    with pytest.raises(NodeTrouble, match=r'driver_node restarted during /execute_grasp '
                                          r'result \(session d1 -> d2\)') as err:
        guard.check('driver_node', 'during /execute_grasp result', 6.0)
    assert err.value.fatal


def test_the_arm_may_be_away_after_any_failed_real_motion_but_a_refusal():
    from push_cell.watch import arm_may_be_away, Heard
    real, sim = Heard(0.0, hardware_id='yumi (real)'), Heard(0.0, hardware_id='yumi (sim)')
    assert arm_may_be_away(real, False, 'push failed: stalled; hold sent')
    assert arm_may_be_away(real, False, 'grasp failed closing the gripper: ...; the arm '
                                        'stays at the grasp pose')
    assert arm_may_be_away(None, False, 'whatever')          # never heard: as real
    assert arm_may_be_away(Heard(0.0), False, 'whatever')    # no hardware id: as real
    assert not arm_may_be_away(real, True, 'grasp executed')
    assert not arm_may_be_away(real, False, 'grasp refused: outside the workspace')
    assert not arm_may_be_away(real, False, 'push refused: pushes in the bin only')
    assert not arm_may_be_away(sim, False, 'object slipped out during lift')


def test_retries_after_node_trouble_are_bounded_in_a_row():
    from push_cell.cell_cycle_node import MAX_NODE_RETRIES
    from push_cell.watch import NodeRetries, NodeTrouble, StepError
    retries = NodeRetries(MAX_NODE_RETRIES)
    trouble = NodeTrouble('grasp_quality_node restarted during /evaluate_grasps', False)
    for _ in range(MAX_NODE_RETRIES - 1):
        retries.failed(trouble)
    retries.succeeded()                          # a step that ran: the count restarts
    for _ in range(MAX_NODE_RETRIES - 1):
        retries.failed(trouble)
    with pytest.raises(StepError, match=r'^3 steps in a row interrupted by a lost or '
                                        r'restarted node, the last: grasp_quality_node'):
        retries.failed(trouble)
