"""driver_node is a lifecycle node: motion goals only in ACTIVE (whole graph, real mode)."""

from graph_utils import call_service, push_goal, spin_until
import pytest

pytestmark = pytest.mark.ros_graph


def change_state(node, transition_id):
    from lifecycle_msgs.srv import ChangeState
    request = ChangeState.Request()
    request.transition.id = transition_id
    return call_service(node, ChangeState, '/driver_node/change_state', request,
                        retries=0).success


def state_label(node):
    from lifecycle_msgs.srv import GetState
    return call_service(node, GetState, '/driver_node/get_state',
                        GetState.Request()).current_state.label


def test_goals_only_when_active(start_node, rclpy_node):
    from lifecycle_msgs.msg import Transition
    from push_interfaces.action import ExecutePush
    from rclpy.action import ActionClient
    start_node('yumi_driver_sim', 'driver_node', params={'mode': 'real', 'autostart': False})
    client = ActionClient(rclpy_node, ExecutePush, '/execute_push')
    assert client.wait_for_server(timeout_sec=60.0)
    assert state_label(rclpy_node) == 'unconfigured'

    def accepted():
        sent = client.send_goal_async(push_goal((-0.06, 0.02, 0.015), (0.06, 0.02, 0.015)))
        assert spin_until(rclpy_node, sent.done, 30.0)
        handle = sent.result()
        if handle.accepted:
            done = handle.get_result_async()
            assert spin_until(rclpy_node, done.done, 60.0)
            assert done.result().result.success, done.result().result.message
        return handle.accepted
    assert not accepted()
    assert change_state(rclpy_node, Transition.TRANSITION_CONFIGURE)
    assert state_label(rclpy_node) == 'inactive' and not accepted()
    assert change_state(rclpy_node, Transition.TRANSITION_ACTIVATE)
    assert state_label(rclpy_node) == 'active' and accepted()   # dry_run: planned, logged
    assert change_state(rclpy_node, Transition.TRANSITION_DEACTIVATE)
    assert not accepted()
