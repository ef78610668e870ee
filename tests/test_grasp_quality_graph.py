"""Whole graph: the installed grasp_quality_node answers /evaluate_grasps over real DDS.

Scenes are what a camera above the bin sees of known meshes (top surfaces only, 2 mm
grid), with footprint, centroid and height filled in as the segmentation node does;
the known answers are those of issue 3.
"""

from graph_utils import call_service, spin_until
from grasp_quality import conversions, synthetic
from grasp_quality.grippers import POINTS_SUCTION_CALIBRATION
import numpy as np
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import EvaluateGrasps
from push_perception.conversions import cloud_msg_from_points
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
import trimesh

pytestmark = pytest.mark.ros_graph

BAR = (0.03, 0.06, 0.03)
#: An easy jaw grasp's calibrated quality: a free 30 mm tall box's best pinch has a
#: quality of about 0.7 (grasp_quality.jaw_hold: 30 mm of points seen, pads about 14 mm
#: below the top, the lowest tip 5 mm above the floor: observed.FLOOR_CLEARANCE), which
#: the jaw map (grippers.POINTS_JAW_CALIBRATION) takes to 0.73 to 0.75 (seeds 0..6
#: in-process; 0.76 to 0.79 with the tip 1 mm up).
EASY_JAW = 0.7


def _scene(*objects):
    observed, _ = synthetic.observe_mesh_scene(list(objects))
    return conversions.scene_msg_from_observed(observed, 'bin')


def _call(node, scene=None, count=0):
    request = EvaluateGrasps.Request(scene=scene or SegmentedScene(), grasps_per_object=count)
    return call_service(node, EvaluateGrasps, '/evaluate_grasps', request, timeout=20.0)


@pytest.fixture(scope='module')
def evaluator(module_ros_env, module_rclpy_node):
    """(process, client node) of one grasp_quality_node with its defaults. Shared: the
    known answers are request scenes, and only the last test publishes a latest scene."""
    return module_ros_env.start('grasp_quality', 'grasp_quality_node'), module_rclpy_node


def test_known_answers_over_the_service(evaluator):
    _, rclpy_node = evaluator
    box = synthetic.box_object
    small = _call(rclpy_node, _scene(box(0.03, (0.0, 0.0, 0.015))))
    assert small.success, small.message
    assert small.parallel_jaw_quality > EASY_JAW
    assert small.best_grasps[0].quality == pytest.approx(small.overall_quality)
    large = _call(rclpy_node, _scene(box(0.08, (0.0, 0.0, 0.04), 0.1)))
    assert large.success and large.parallel_jaw_quality == 0.0
    # A flat 80 mm top seals under every perturbation: robust quality 1, the map's top.
    assert large.suction_quality == pytest.approx(POINTS_SUCTION_CALIBRATION[1][-1])
    assert large.best_grasps[0].kind == 'suction'
    corner = _call(rclpy_node, _scene(box(0.03, (0.185, 0.135, 0.015))))
    moved = _call(rclpy_node, _scene(box(0.03, (0.14, 0.09, 0.015))))
    assert corner.parallel_jaw_quality == 0.0 and moved.parallel_jaw_quality > EASY_JAW
    pressed = _call(rclpy_node, _scene(box(BAR, (0.0, 0.0, 0.015)),
                                       box(BAR, (0.03, 0.0, 0.015))))
    apart = _call(rclpy_node, _scene(box(BAR, (0.0, 0.0, 0.015)),
                                     box(BAR, (0.07, 0.0, 0.015))))
    assert pressed.parallel_jaw_quality == 0.0 and apart.parallel_jaw_quality > EASY_JAW
    sphere = trimesh.creation.icosphere(3, 0.004)
    tiny = _call(rclpy_node, _scene((sphere, trimesh.transformations.translation_matrix(
        (0.0, 0.0, 0.004)), 0.002)))
    assert tiny.success and tiny.suction_quality == 0.0
    same = _call(rclpy_node, _scene(box(0.03, (0.0, 0.0, 0.015))))
    assert same.parallel_jaw_quality == small.parallel_jaw_quality


def test_bad_input_and_latest_scene(evaluator):
    proc, rclpy_node = evaluator
    none = _call(rclpy_node)
    assert not none.success and 'no /perception/objects yet' in none.message
    few = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    few.objects[0].points = cloud_msg_from_points(np.zeros((0, 3)), 'bin')
    bad = _call(rclpy_node, few)
    assert not bad.success and 'expected at least 10 points of object 0' in bad.message
    nan = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    nan.objects[0].height = float('nan')
    assert 'expected finite object 0 height >= 0, got nan' in _call(rclpy_node, nan).message
    # The node survived every bad request and now takes the latest published scene.
    pub = rclpy_node.create_publisher(
        SegmentedScene, '/perception/objects',
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
    scene = _scene(synthetic.box_object(0.03, (0.05, 0.05, 0.015)))
    assert spin_until(rclpy_node, lambda: pub.get_subscription_count() > 0, 10.0)
    answer = None
    for _ in range(20):
        # A latest scene must be fresh (max_scene_age): stamp it now, as a camera does.
        scene.header.stamp = rclpy_node.get_clock().now().to_msg()
        pub.publish(scene)
        answer = _call(rclpy_node)
        if answer.success:
            break
        spin_until(rclpy_node, lambda: False, 0.1)
    assert answer.success, answer.message
    assert answer.parallel_jaw_quality > EASY_JAW and answer.best_grasps[0].object_id == 0
    assert proc.poll() is None
