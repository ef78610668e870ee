"""grasp_quality_node intake without a graph: freshness, the shared scene check,
limits, parameter ranges (issue 13)."""

import time

from builtin_interfaces.msg import Time
from grasp_quality import conversions, synthetic
from grasp_quality.grasp_quality_node import (GraspQualityNodeParams, params_from_values,
                                              respond)
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import EvaluateGrasps
import pytest

PARAMS = GraspQualityNodeParams()
S = 10**9


def _scene(*centres, stamp_ns=0):
    objects = [synthetic.box_object(0.03, (x, y, 0.015)) for x, y in centres]
    observed, _ = synthetic.observe_mesh_scene(objects)
    msg = conversions.scene_msg_from_observed(observed, 'bin')
    msg.header.stamp = Time(sec=stamp_ns // S, nanosec=stamp_ns % S)
    return msg


def _evaluate(scene=None, latest=None, now_ns=None, params=PARAMS, count=10):
    request = EvaluateGrasps.Request(scene=scene or SegmentedScene(), grasps_per_object=count)
    return respond(request, latest, params, now_ns)


def _shift(cluster, dx):
    """Move a whole cluster (points, footprint, centroid) by dx along x."""
    cluster.centroid.x += dx
    for p in cluster.footprint.points:
        p.x += dx
    pts = conversions.points_from_cloud_msg(cluster.points)
    pts[:, 0] += dx
    cluster.points = conversions.cloud_msg_from_points(pts, 'bin')


def test_freshness_of_the_latest_scene():
    now = time.time_ns()
    assert _evaluate(latest=_scene((0.0, 0.0), stamp_ns=now - S), now_ns=now).success
    stale = _evaluate(latest=_scene((0.0, 0.0), stamp_ns=now - 50 * S), now_ns=now)
    assert not stale.success and 'got one 50.000 s old' in stale.message
    assert 'max_scene_age = 2 s' in stale.message
    assert 'header.stamp 0' in _evaluate(latest=_scene((0.0, 0.0)), now_ns=now).message
    # A request's own scene is evaluated as sent, however old its stamp.
    sent = _evaluate(_scene((0.0, 0.0), stamp_ns=now - 3600 * S), now_ns=now)
    # A free 30 mm cube: its calibrated jaw success probability (issue 24, the hold
    # model through the jaw map) is 0.694 with 10 grasps (0.749 before the lowest
    # finger tip moved from 1 to 5 mm above the floor: observed.FLOOR_CLEARANCE).
    assert sent.success and sent.parallel_jaw_quality > 0.65


def test_a_grasp_outside_the_bin_is_refused():
    scene = _scene((0.0, 0.0))
    _shift(scene.objects[0], 0.30 + 0.20)       # 30 cm past the wall at x = 0.20
    answer = _evaluate(scene)
    assert not answer.success and answer.best_grasps == []
    assert 'expected object 0 centroid inside the bin interior' in answer.message
    assert '(object outside the bin)' in answer.message


def test_footprint_outside_the_bin_is_refused_not_dropped():
    scene = _scene((0.0, 0.0), (0.1, 0.0))
    _shift(scene.objects[1], 0.099)             # centroid x 0.199, footprint to 0.214
    answer = _evaluate(scene)
    assert not answer.success
    assert 'expected object 1 footprint inside the bin (tolerance 0.01 m)' in answer.message


def test_points_outside_the_bin_are_refused():
    scene = _scene((0.0, 0.0))
    pts = conversions.points_from_cloud_msg(scene.objects[0].points)
    pts[0, 0] = 0.5
    scene.objects[0].points = conversions.cloud_msg_from_points(pts, 'bin')
    assert 'expected object 0 points inside the bin' in _evaluate(scene).message


def test_points_of_another_object_or_frame_are_refused():
    """A cluster's points must be on its own footprint, below its height and in the
    scene's frame: grasps are labelled with the object whose points they were
    planned on."""
    scene = _scene((-0.1, 0.0), (0.1, 0.0))
    pts = conversions.points_from_cloud_msg(scene.objects[1].points)
    pts[:, 0] -= 0.15                           # object 1's points 15 cm off its outline
    scene.objects[1].points = conversions.cloud_msg_from_points(pts, 'bin')
    answer = _evaluate(scene)
    assert not answer.success and answer.best_grasps == []
    assert 'expected object 1 points within its footprint (tolerance 0.01 m)' in answer.message
    scene = _scene((0.0, 0.0))
    scene.objects[0].points.header.frame_id = 'phoxi_camera'
    answer = _evaluate(scene)
    assert not answer.success
    assert "expected object 0 points in the scene's frame 'bin'" in answer.message


@pytest.mark.parametrize('edit, match', [
    (lambda s: setattr(s.objects[1], 'id', 0), 'expected unique object ids, got id 0 twice'),
    (lambda s: setattr(s.objects[0].centroid, 'x', 0.15),
     'expected object 0 centroid inside its own footprint'),
    (lambda s: setattr(s.objects[0].centroid, 'y', float('nan')),
     'expected finite object 0 centroid'),
    (lambda s: setattr(s.objects[0].footprint, 'points', s.objects[0].footprint.points[:2]),
     r'expected object 0 footprint of shape \(k, 2\) with k >= 3'),
])
def test_shared_refusals(edit, match):
    import re
    scene = _scene((0.0, 0.0), (0.1, 0.0))
    edit(scene)
    answer = _evaluate(scene)
    assert not answer.success and re.search(match, answer.message), answer.message


def test_limits():
    few = params_from_values({'max_objects': 1}, PARAMS)
    assert _evaluate(_scene((0.0, 0.0), (0.1, 0.0)), params=few).message == (
        'bad request: expected at most max_objects = 1 objects in the scene, got 2')
    scene = _scene((0.0, 0.0))
    n = scene.objects[0].points.width
    small = params_from_values({'max_points': n - 1}, PARAMS)
    assert f'got {n}' in _evaluate(scene, params=small).message
    capped = params_from_values({'max_grasps_per_object': 50, 'grasps_per_object': 50},
                                PARAMS)
    assert 'expected grasps_per_object <= 50 (max_grasps_per_object), got 51' in \
        _evaluate(scene, params=capped, count=51).message


@pytest.mark.parametrize('values, match', [
    ({'samples': 10**6}, r'expected samples an integer in \[1, 1024\]'),
    ({'max_scene_age': -1.0}, r'expected max_scene_age a number in \[0.01, 3600\]'),
    ({'friction': float('inf')}, 'expected friction'),
    ({'grasps_per_object': 2000}, 'expected grasps_per_object <= max_grasps_per_object = '
                                  '1000, got 2000'),
    ({'max_objects': 10**6}, r'expected max_objects an integer in \[1, 500\]'),
    ({'density': 0.0}, r'expected density a number in \[1, 25000\]'),
])
def test_parameter_ranges(values, match):
    with pytest.raises(ValueError, match=match):
        params_from_values(values, PARAMS)


def test_scene_data_message():
    msg = _scene((0.0, 0.0), (0.1, 0.0), stamp_ns=5 * S)
    data = conversions.scene_data_from_msg(msg)
    assert data.stamp_ns == 5 * S and len(data.objects) == 2
    assert data.objects[1].num_points == len(data.objects[1].points) > 10
    assert conversions.scene_data_from_msg(msg, with_points=False).objects[0].points is None


def test_quality_budget_bounds_the_sample_parameters():
    assert PARAMS.max_quality_samples == 50 * (1000 * 4 + 5 * 32)
    scene = _scene((0.0, 0.0), (0.1, 0.0))
    heavy = params_from_values({'samples': 1024, 'refine_count': 100, 'screen_samples': 64},
                               PARAMS)
    answer = _evaluate(scene, params=heavy, count=1000)
    assert not answer.success
    assert answer.message == (
        'bad request: expected objects x (grasps_per_object x screen_samples + refine_count '
        'x samples) <= max_quality_samples = 208000 perturbation samples per gripper, got '
        '2 x (1000 x 64 + 100 x 1024) = 332800')
    assert _evaluate(scene, params=heavy, count=10).success      # a small request fits
