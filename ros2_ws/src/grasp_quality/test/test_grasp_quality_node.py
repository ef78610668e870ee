"""Node logic without a graph: messages in, response out (grasp_quality_node.respond)."""

from dataclasses import replace
import pathlib
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point32
from grasp_quality import conversions, synthetic
from grasp_quality.grasp_quality_node import GraspQualityNodeParams, params_from_values, respond
import numpy as np
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import EvaluateGrasps
from push_perception.conversions import cloud_msg_from_points
import pytest
import yaml

PARAMS = GraspQualityNodeParams()


def _scene(*objects, frame='bin'):
    observed, _ = synthetic.observe_mesh_scene(list(objects))
    return conversions.scene_msg_from_observed(observed, frame)


def _stamped(scene):
    """``scene`` stamped now (a latest scene must be fresh: max_scene_age)."""
    now = time.time_ns()
    scene.header.stamp = Time(sec=now // 10**9, nanosec=now % 10**9)
    return scene


def _request(scene=None, count=0):
    return EvaluateGrasps.Request(scene=scene or SegmentedScene(), grasps_per_object=count)


def test_small_box_from_request_and_latest_scene():
    scene = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    answer = respond(_request(scene), None, PARAMS)
    assert answer.success, answer.message
    # The calibrated success probability of a free 30 mm cube's jaw grasp (issue 24's
    # maps: 0.73 to 0.75 for seeds 0..6; 0.76 to 0.79 before the lowest finger tip
    # moved from 1 to 5 mm above the floor, where the hold model rates the shallower
    # pads lower: observed.FLOOR_CLEARANCE).
    assert answer.parallel_jaw_quality > 0.7
    assert answer.overall_quality == max(answer.parallel_jaw_quality, answer.suction_quality)
    best = answer.best_grasps[0]
    assert best.quality == pytest.approx(answer.overall_quality) and best.object_id == 0
    q = best.pose.orientation
    assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
    # Empty request scene: the latest /perception/objects, same seed, same answer.
    again = respond(_request(), _stamped(scene), PARAMS)
    assert again.success and again.parallel_jaw_quality == answer.parallel_jaw_quality
    fewer = respond(_request(scene, 10), None, PARAMS)
    assert fewer.success and '10 grasps per object' in fewer.message


def test_grasps_of_quality_0_only_on_request():
    """An 80 mm box (wider than the stroke) under a cup too weak to lift anything: Q_o* 0
    either way; ``include_zero_quality`` adds its collision-free suction grasp at 0."""
    weak = replace(PARAMS, suction_vacuum_force=0.01)
    scene = _scene(synthetic.box_object(0.08, (0.0, 0.0, 0.04)))
    plain = respond(_request(scene), None, weak)
    asked = EvaluateGrasps.Request(scene=scene, include_zero_quality=True)
    zero = respond(asked, None, weak)
    assert plain.success and zero.success, (plain.message, zero.message)
    assert plain.overall_quality == zero.overall_quality == 0.0
    assert list(plain.best_grasps) == []
    assert [(g.kind, g.quality) for g in zero.best_grasps] == [('suction', 0.0)]


def test_bad_requests_are_named():
    empty = respond(_request(), None, PARAMS)
    assert not empty.success and 'no /perception/objects yet' in empty.message
    assert 'got 0' in respond(_request(), _stamped(SegmentedScene()), PARAMS).message
    scene = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    other = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)), frame='world')
    assert "got frame 'world'" in respond(_request(other), None, PARAMS).message
    assert 'grasps_per_object <= 1000' in respond(_request(scene, 5000), None, PARAMS).message
    few = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    few.objects[0].points = cloud_msg_from_points(
        np.array([[0.0, 0.0, 0.03], [0.001, 0.0, 0.03], [0.0, 0.001, 0.03]]), 'bin')
    assert 'expected at least 10 points of object 0' in respond(_request(few), None,
                                                                PARAMS).message
    nan = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    nan.objects[0].footprint.points[0] = Point32(x=float('nan'), y=0.0, z=0.0)
    answer = respond(_request(nan), None, PARAMS)
    assert not answer.success and 'finite object 0 footprint vertices' in answer.message


def test_nan_points_are_dropped_not_fatal():
    scene = _scene(synthetic.box_object(0.03, (0.0, 0.0, 0.015)))
    pts = conversions.points_from_cloud_msg(scene.objects[0].points)
    pts[::7] = np.nan
    scene.objects[0].points = cloud_msg_from_points(pts, 'bin')
    answer = respond(_request(scene), None, PARAMS)
    # The node's calibrated points model gives this isolated cube about 0.84.
    assert answer.success and answer.parallel_jaw_quality > 0.7


def test_parameters_validated_as_a_whole():
    assert params_from_values({'samples': 8, 'bin_size': [0.5, 0.4, 0.2]}, PARAMS).samples == 8
    with pytest.raises(ValueError, match='expected a non-empty bin_frame'):
        params_from_values({'bin_frame': ''}, PARAMS)
    with pytest.raises(ValueError, match='bin_size'):
        params_from_values({'bin_size': [0.4, 0.3]}, PARAMS)
    with pytest.raises(ValueError, match='expected max_width > 0'):
        params_from_values({'jaw_max_width': -0.01}, PARAMS)
    with pytest.raises(ValueError, match='expected friction > 0'):
        replace(PARAMS, friction=0.0).quality_params()


def test_the_workspace_rule_follows_the_parameters():
    from push_core.reach import GraspReach
    assert PARAMS.quality_params().reach == GraspReach()
    narrow = params_from_values({'workspace_min': [-0.1, -0.1, 0.0],
                                 'approach_height': 0.2}, PARAMS).quality_params().reach
    assert narrow == GraspReach(workspace_min=(-0.1, -0.1, 0.0), approach_height=0.2)
    with pytest.raises(ValueError, match='expected workspace_min < workspace_max'):
        params_from_values({'workspace_min': [0.3, -0.1, 0.0]}, PARAMS)
    with pytest.raises(ValueError, match='expected 0 <= min_push_height < approach_height'):
        params_from_values({'min_push_height': 0.2}, PARAMS)


def test_the_yaml_holds_the_dataclass_defaults():
    path = pathlib.Path(__file__).parents[1] / 'config' / 'grasp_quality.yaml'
    values = yaml.safe_load(path.read_text())['grasp_quality_node']['ros__parameters']
    for name, value in values.items():
        default = getattr(PARAMS, name)
        if isinstance(default, tuple):
            assert tuple(value) == pytest.approx(default), name
        elif isinstance(default, str):
            assert value == default, name
        else:
            assert value == pytest.approx(default), name
    # The calibration maps are in it (they are the fitted defaults, issue 24).
    assert {'jaw_calibration_quality', 'suction_calibration_probability'} <= set(values)
