"""A motion goal whose acceptance never reaches cell_cycle_node: the step stops with the
reason and the goal, accepted late by the driver, is cancelled (the real node object and
a real rclpy action server in this process, over DDS in a private domain)."""

import time

from push_interfaces.action import ExecutePush
import pytest

pytestmark = pytest.mark.ros_graph


class SlowDriver:
    """An /execute_push server that answers a goal request only after ``delay`` s (its
    acceptance is lost to a client waiting less), then runs the goal for ``run`` s unless
    it is cancelled; ``outcomes`` lists 'cancelled' or 'completed' per goal."""

    def __init__(self, context, delay: float, run: float):
        from rclpy.action import ActionServer, CancelResponse, GoalResponse
        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.node import Node
        self.node = Node('slow_driver', context=context)
        self.outcomes = []
        self.delay, self.run = delay, run

        def on_goal(_):
            time.sleep(self.delay)
            return GoalResponse.ACCEPT

        self.server = ActionServer(self.node, ExecutePush, '/execute_push', self._execute,
                                   goal_callback=on_goal,
                                   cancel_callback=lambda _: CancelResponse.ACCEPT,
                                   callback_group=ReentrantCallbackGroup())

    def _execute(self, handle):
        deadline = time.monotonic() + self.run
        while time.monotonic() < deadline:
            if handle.is_cancel_requested:
                handle.canceled()
                self.outcomes.append('cancelled')
                return ExecutePush.Result(success=False, message='cancelled')
            time.sleep(0.02)
        handle.succeed()
        self.outcomes.append('completed')
        return ExecutePush.Result(success=True, message='push executed')


@pytest.fixture
def graph(in_process_cycle):
    return in_process_cycle(lambda context: SlowDriver(context, delay=1.5, run=6.0),
                            service_timeout=1.0)


def test_a_goal_accepted_after_the_wait_stops_the_step_and_is_cancelled(graph):
    from push_cell.cell_cycle_node import StepError
    cycle, driver = graph
    start = time.monotonic()
    with pytest.raises(StepError) as err:
        cycle._execute(cycle.push_action, ExecutePush.Goal(), '/execute_push')
    assert str(err.value).startswith('no answer from /execute_push goal within 1 s: the '
                                     'driver may have accepted the goal and be moving; ')
    assert str(err.value).endswith('it cancelled 1 goal(s) when asked to cancel all')
    # Cancelled long before its 6 s would have ended, by the repeated cancel-all: the
    # first request came before the late acceptance.
    deadline = time.monotonic() + 5.0
    while not driver.outcomes and time.monotonic() < deadline:
        time.sleep(0.05)
    assert driver.outcomes == ['cancelled']
    assert time.monotonic() - start < 6.0
