"""What cell_cycle_node does with a motion goal's result and its driver (the real node
object and a real rclpy action server in this process, over DDS in a private domain):
a failed goal of the real driver may leave the arm in the bin, so the cycle stops; the
sim driver's misses and any refusal are ordinary failures; a stop since the decision
sends no goal; a driver restart during a goal is fatal."""

import threading
import time

from push_interfaces.action import ExecuteGrasp
import pytest

pytestmark = pytest.mark.ros_graph


class Driver:
    """An /execute_grasp server answering every goal with ``answer`` (success, message)
    after ``run`` s; ``goals`` counts the goals it executed, ``ended`` is set once one
    ended."""

    def __init__(self, context, answer, run=0.0):
        from rclpy.action import ActionServer, CancelResponse, GoalResponse
        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.node import Node
        self.node = Node('fake_driver', context=context)
        self.answer, self.run, self.goals, self.ended = answer, run, 0, threading.Event()
        self.reject = False  # as driver_node rejects goals while inactive or busy
        self.server = ActionServer(
            self.node, ExecuteGrasp, '/execute_grasp', self._execute,
            goal_callback=lambda _: GoalResponse.REJECT if self.reject else GoalResponse.ACCEPT,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup())

    def _execute(self, handle):
        self.goals += 1
        time.sleep(self.run)
        ok, message = self.answer
        handle.succeed() if ok else handle.abort()
        self.ended.set()
        return ExecuteGrasp.Result(success=ok, message=message)


@pytest.fixture
def graph(in_process_cycle):
    return in_process_cycle(
        lambda context: Driver(context, (False, 'grasp failed during the lift: stalled')),
        service_timeout=2.0)


def heard(cycle, hardware_id, session='d1'):
    cycle.watch.heard('driver_node', time.monotonic(), session, '', 0, hardware_id)


def grasp(cycle):
    return cycle._execute(cycle.grasp_action, ExecuteGrasp.Goal(), '/execute_grasp')


def test_a_failed_real_motion_stops_the_cycle_a_sim_miss_or_a_refusal_does_not(graph):
    from push_cell.cell_cycle_node import StepError
    cycle, driver = graph
    # A driver never heard counts as real.
    driver.answer = (False, 'object slipped out during hold')
    with pytest.raises(StepError, match='the arm may not be home'):
        grasp(cycle)
    heard(cycle, 'yumi (sim)')      # the sim driver's miss is a failure, no more
    assert grasp(cycle) == (False, 'object slipped out during hold')
    heard(cycle, 'yumi (real)')
    driver.answer = (False, 'grasp failed during the lift: stalled; hold sent')
    with pytest.raises(StepError, match=r'^/execute_grasp failed and the arm may not be '
                                        r'home \(grasp failed during the lift: stalled; '
                                        r'hold sent\): the cycle stops'):
        grasp(cycle)
    heard(cycle, 'yumi (real)')
    driver.answer = (False, 'grasp refused: approach 25.0 deg from vertical')
    assert grasp(cycle) == (False, 'grasp refused: approach 25.0 deg from vertical')
    heard(cycle, 'yumi (real)')
    driver.answer = (True, 'grasp executed')
    assert grasp(cycle) == (True, 'grasp executed')
    assert driver.goals == 5
    # A goal the real driver rejects (inactive, busy): nothing moved, a refusal.
    driver.reject = True
    heard(cycle, 'yumi (real)')
    assert grasp(cycle) == (False, 'grasp refused: /execute_grasp rejected the goal (the '
                                   'driver is inactive or busy; nothing moved)')
    assert driver.goals == 5


def test_a_stop_since_the_decision_sends_no_goal(graph):
    from push_cell.waits import StopRequested
    cycle, driver = graph
    heard(cycle, 'yumi (sim)')
    cycle._stop.set()
    with pytest.raises(StopRequested):
        grasp(cycle)
    time.sleep(0.5)
    assert driver.goals == 0


def test_a_driver_restart_during_a_goal_is_fatal(graph):
    from push_cell.watch import NodeTrouble
    cycle, driver = graph
    driver.run, driver.answer = 2.0, (True, 'grasp executed')
    heard(cycle, 'yumi (real)', 'd1')
    cycle.guard.start_run(['driver_node'])
    restart = threading.Timer(0.5, heard, (cycle, 'yumi (real)', 'd2'))
    restart.start()
    with pytest.raises(NodeTrouble, match=r'driver_node restarted during /execute_grasp '
                                          r'result \(session d1 -> d2\).*the arm may be '
                                          r'anywhere') as err:
        grasp(cycle)
    restart.join()
    assert err.value.fatal
    assert driver.ended.wait(5.0)   # the fake's goal ends before the graph is torn down
    time.sleep(0.5)                 # and its result reaches the cycle's client


def test_a_driver_lost_after_the_decision_sends_no_goal_and_counts_nothing(graph):
    """The hold before a goal can last node_wait: the decision's scene is then from
    before the loss, so no goal goes out; the step is decided again on a fresh scene
    (a non-fatal NodeTrouble) and no action is counted."""
    from push_cell.watch import NodeTrouble
    cycle, driver = graph
    driver.answer = (True, 'grasp executed')
    cycle.watch.heard('driver_node', time.monotonic() - 10.0, 'd1', '', 0, 'yumi (real)')
    cycle.guard.start_run(['driver_node'])
    back = threading.Timer(0.5, heard, (cycle, 'yumi (real)', 'd1'))
    back.start()
    cycle._action = 'grasp'
    with pytest.raises(NodeTrouble, match=r'driver_node was lost before /execute_grasp '
                                          r'\(\d+\.\d s\): no goal sent') as err:
        grasp(cycle)
    back.join()
    assert not err.value.fatal and cycle._action is None
    time.sleep(0.3)
    assert driver.goals == 0
    heard(cycle, 'yumi (real)', 'd1')
    assert grasp(cycle) == (True, 'grasp executed')    # heard again: the goal goes out
