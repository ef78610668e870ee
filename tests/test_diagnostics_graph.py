"""/diagnostics of driver_node, cell_cycle_node and cloud_replay_node, whole graph.

Each node publishes one ``DiagnosticStatus`` named ``<node>: <input>`` at about 1 Hz
(real processes over DDS; the arm is the controller STAND-IN of tests/standins/).
"""

import time

from graph_utils import call_service, spin_until
from real_cell_utils import DRIVER, END, push_goal, START, start_standin

OK, WARN, ERROR, STALE = b'\x00', b'\x01', b'\x02', b'\x03'


class Diagnostics:
    """Every status of ``name`` on /diagnostics, with its arrival time (monotonic)."""

    def __init__(self, node, name):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.seen = node, []
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: self.seen.extend(
            (time.monotonic(), s) for s in m.status if s.name == name), 50)

    def wait(self, predicate, timeout):
        """The first status after now that satisfies ``predicate`` (None on timeout)."""
        n = len(self.seen)
        spin_until(self.node, lambda: any(predicate(s) for _, s in self.seen[n:]), timeout)
        return next((s for _, s in self.seen[n:] if predicate(s)), None)

    def period(self, count=3, timeout=10.0):
        """Mean seconds between the next ``count`` + 1 statuses."""
        n = len(self.seen)
        assert spin_until(self.node, lambda: len(self.seen) >= n + count + 1, timeout)
        times = [t for t, _ in self.seen[n:n + count + 1]]
        return (times[-1] - times[0]) / count


def values(status):
    return {kv.key: kv.value for kv in status.values}


def test_real_driver_diagnostics_ok_warn_stale(start_node, ros_env, rclpy_node):
    """OK while /joint_states flow (about 125 Hz), WARN with the refusal message after a
    refused push, STALE once the stand-in stalls for more than 2 s."""
    from push_interfaces.action import ExecutePush
    from rclpy.action import ActionClient
    diags = Diagnostics(rclpy_node, 'driver_node: /joint_states')
    start_standin(ros_env)
    start_node('yumi_driver_sim', 'driver_node', params=DRIVER)
    status = diags.wait(lambda s: s.level == OK and float(
        values(s)['joint state rate (Hz)']) > 60.0, 60.0)
    assert status is not None, diags.seen[-1:]
    assert status.hardware_id == 'yumi (real)'
    assert float(values(status)['joint state age (s)']) < 0.5
    assert 0.7 <= diags.period() <= 1.4
    # A refused push: WARN, its message is the last refusal.
    client = ActionClient(rclpy_node, ExecutePush, '/execute_push')
    assert client.wait_for_server(timeout_sec=30.0)
    result = _push(rclpy_node, client, (0.0, 0.0, 0.5), (0.05, 0.0, 0.5))
    assert not result.success and result.message.startswith('push refused: ')
    status = diags.wait(lambda s: s.level == WARN, 5.0)
    assert status is not None and values(status)['last refusal'] == result.message
    assert values(status)['refused'] == '1' and values(status)['processed'] == '1'
    # The controller stalls 0.5 s into a push (the stand-in's faults start with a
    # trajectory): the push fails, and 2 s without /joint_states is STALE.
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    req = SetParameters.Request(parameters=[
        Parameter('fault', value='stall').to_parameter_msg(),
        Parameter('fault_after', value=0.5).to_parameter_msg()])
    call_service(rclpy_node, SetParameters, '/joint_trajectory_controller/set_parameters', req)
    result = _push(rclpy_node, client, START, END)
    assert not result.success and 'joint states stale' in result.message
    status = diags.wait(lambda s: s.level == STALE, 6.0)
    assert status is not None, diags.seen[-1:]
    assert 'no joint state for' in status.message
    assert values(status)['last refusal'] == result.message
    assert values(status)['refused'] == '2'
    assert float(values(status)['last processing time (ms)']) > 500.0


def _push(node, client, start, end):
    sent = client.send_goal_async(push_goal(start, end))
    assert spin_until(node, sent.done, 30.0) and sent.result().accepted
    done = sent.result().get_result_async()
    assert spin_until(node, done.done, 30.0)
    return done.result().result
