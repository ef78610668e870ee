"""/diagnostics of driver_node, cell_cycle_node and cloud_replay_node, whole graph.

Each node publishes one ``DiagnosticStatus`` named ``<node>: <input>`` at about 1 Hz
(real processes over DDS; the arm is the controller STAND-IN of tests/standins/).
"""

import time

from graph_utils import call_service, probe_result, spin_until, start_cycle
import pytest
from real_cell_utils import DRIVER, END, push_goal, START, start_standin

pytestmark = [pytest.mark.ros_graph, pytest.mark.real_time]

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
    # A probe (refused for its height, moves nothing): resent if this fresh client's
    # first goal response is lost (graph_utils.send_probe_goal), so the driver may have
    # refused it more than once; every goal so far was refused.
    result = probe_result(rclpy_node, client)
    assert not result.success and result.message.startswith('push refused: ')
    status = diags.wait(lambda s: s.level == WARN, 5.0)
    assert status is not None and values(status)['last refusal'] == result.message
    refused = int(values(status)['refused'])
    assert refused >= 1 and values(status)['processed'] == str(refused)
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
    assert int(values(status)['refused']) > refused
    assert values(status)['processed'] == values(status)['refused']
    assert float(values(status)['last processing time (ms)']) > 500.0


def _push(node, client, start, end):
    sent = client.send_goal_async(push_goal(start, end))
    assert spin_until(node, sent.done, 30.0) and sent.result().accepted
    done = sent.result().get_result_async()
    assert spin_until(node, done.done, 30.0)
    return done.result().result


def test_cell_cycle_diagnostics_idle_stale_warn(start_node, rclpy_node):
    """Idle: OK at about 1 Hz. Running without scenes: STALE after 5 s of waiting.
    Scenes at 5 Hz, but no /evaluate_grasps: the step fails and stops the cycle, ERROR
    with that reason and the scene rate. (The scenes are published by the test, as
    segmentation_node would.)"""
    from geometry_msgs.msg import Point, Point32, Polygon
    from push_interfaces.msg import ObjectCluster, SegmentedScene
    diags = Diagnostics(rclpy_node, 'cell_cycle_node: /perception/objects')
    start_node('push_cell', 'cell_cycle_node',
               params={'capture_service': '/no_capture_here', 'scene_timeout': 20.0,
                       'service_timeout': 2.0, 'retries': 0})
    status = diags.wait(lambda s: s.level == OK, 60.0)
    assert status is not None and status.message == 'cycle idle', diags.seen[-1:]
    assert 0.7 <= diags.period() <= 1.4
    # A lost answer (None) is judged by the state below (5 s, inside the 20 s scene_timeout).
    started = start_cycle(rclpy_node, timeout=5.0)
    assert started is None or started.success, started.message
    status = diags.wait(lambda s: s.level == STALE, 9.0)
    assert status is not None, diags.seen[-1:]
    assert 'while the cycle waits' in status.message and values(status)['state'] == 'running'
    pub = rclpy_node.create_publisher(SegmentedScene, '/perception/objects', 10)
    square = [Point32(x=x, y=y) for x, y in ((0.0, 0.0), (0.03, 0.0), (0.03, 0.03),
                                             (0.0, 0.03))]

    def publish():
        scene = SegmentedScene()
        scene.header.frame_id = 'bin'
        scene.header.stamp = rclpy_node.get_clock().now().to_msg()
        scene.objects = [ObjectCluster(id=1, centroid=Point(x=0.015, y=0.015, z=0.01),
                                       height=0.02, footprint=Polygon(points=square))]
        pub.publish(scene)
    timer = rclpy_node.create_timer(0.2, publish)
    try:
        status = diags.wait(lambda s: s.level == ERROR, 15.0)
    finally:
        rclpy_node.destroy_timer(timer)
    assert status is not None, diags.seen[-1:]
    # A fault that stopped the cycle is ERROR (issue 28), naming it.
    assert status.message == 'cycle stopped: service /evaluate_grasps not available after 2 s'
    assert values(status)['state'] == 'stopped' and values(status)['refused'] == '1'
    assert float(values(status)['scene rate (Hz)']) > 2.0
    assert float(values(status)['scene age (s)']) < 1.0


def test_cloud_replay_diagnostics_ok(start_node, rclpy_node):
    """Replaying at 5 Hz: OK at about 1 Hz with the count and the rate. (The ERROR a
    failing replay sends as it exits is best effort; it is unit-tested.)"""
    import pathlib
    from sensor_msgs.msg import PointCloud2
    data = pathlib.Path(__file__).resolve().parent / 'data'
    rclpy_node.create_subscription(PointCloud2, '/camera/points', lambda _: None, 2)
    diags = Diagnostics(rclpy_node, 'cloud_replay_node: /camera/points')
    start_node('push_perception', 'cloud_replay_node',
               params={'bag': str(data / 'separated_3'), 'rate': 5.0, 'loop': True})
    status = diags.wait(lambda s: s.level == OK and s.message == 'replaying'
                        and int(values(s)['published']) >= 10, 60.0)
    assert status is not None, diags.seen[-1:]
    assert 4.0 <= float(values(status)['cloud rate (Hz)']) <= 6.0
    assert values(status)['last error'] == 'none'
    assert status.hardware_id == str(data / 'separated_3')
    assert 0.7 <= diags.period() <= 1.4
