"""The real-mode chain: PhoXi-like cloud -> segmentation -> planner -> driver -> controller.

The camera side is this test's own publisher of a PhoXi-like frame (organised, frame
``phoxi_camera_sensor``, (0, 0, 0) for no return, reliable QoS) rendered from a seeded
simulated heap; the arm side is the 14-joint controller STAND-IN process. Everything
between is the installed nodes: ``segmentation_node`` and ``planner_node`` with their
shipped configs, ``driver_node`` in real mode with ``dry_run:=false``.
"""

from graph_utils import call_service, spin_until
import numpy as np
import pytest
from real_cell_utils import Cell, DRIVER, start_standin, trajectory, yumi_home

pytestmark = [pytest.mark.ros_graph, pytest.mark.real_time]

SENSOR_FRAME = 'phoxi_camera_sensor'


def phoxi_like_cloud(seed=2, n_objects=5):
    """An organised cloud of a settled heap as the PhoXi driver sends it."""
    from push_sim.camera import CameraParams
    from yumi_driver_sim.conversions import cloud_msg_from_organised
    from push_sim.sim_cell import SimCell, SimConfig
    with SimCell(SimConfig(camera=CameraParams(width=320, height=240, frame_id=SENSOR_FRAME),
                           with_robot=False)) as cell:
        cell.load_heap(seed, n_objects)
        points = cell.render_cloud()
    points = np.where(np.isfinite(points), points, 0.0)   # PhoXi: (0, 0, 0) = no return
    return cloud_msg_from_organised(points, SENSOR_FRAME)


def test_cloud_to_plan_to_arrival_on_the_controller(start_node, ros_env, rclpy_node):
    from conftest import INSTALL
    from push_interfaces.msg import SegmentedScene
    from push_interfaces.srv import PlanPush
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    def params_file(pkg, name):
        return ['--params-file', str(INSTALL / pkg / 'share' / pkg / 'config' / name)]

    start_standin(ros_env)
    start_node('yumi_driver_sim', 'driver_node', params=DRIVER)
    start_node('push_perception', 'segmentation_node',
               *params_file('push_perception', 'segmentation.yaml'), '-p',
               f'sensor_frame:={SENSOR_FRAME}')
    start_node('push_planner', 'planner_node', *params_file('push_planner', 'planner.yaml'))
    cloud = phoxi_like_cloud()
    camera = rclpy_node.create_publisher(
        PointCloud2, '/camera/points', QoSProfile(depth=1,
                                                  reliability=ReliabilityPolicy.RELIABLE))
    scenes = []
    rclpy_node.create_subscription(SegmentedScene, '/perception/objects', scenes.append, 10)

    def publish():
        cloud.header.stamp = rclpy_node.get_clock().now().to_msg()
        camera.publish(cloud)

    rclpy_node.create_timer(1.0, publish)
    assert spin_until(rclpy_node, lambda: scenes and scenes[-1].objects, 60.0), \
        'no segmented scene of the PhoXi-like cloud'
    cell = Cell(rclpy_node, ros_env)
    # The segmented scene goes in the request: the planner need not have seen it yet.
    plan = call_service(rclpy_node, PlanPush, '/plan_push', PlanPush.Request(
        policy='boundary_shear', scene=scenes[-1]))
    assert plan.success, plan.message
    push = plan.push
    status, result, t_result, (t_traj, msg) = cell.push(
        start=(push.start.x, push.start.y, push.start.z),
        end=(push.end.x, push.end.y, push.end.z))
    assert result.success, result.message
    assert 'trajectory executed' in result.message and 'arrived' in result.message
    names, _, _, duration = trajectory(msg, yumi_home())
    assert len(names) == 14 and t_result - t_traj >= duration - 0.05
