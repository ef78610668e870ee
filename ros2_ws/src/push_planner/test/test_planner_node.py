"""Tests of planner_node's logic without a ROS graph: parameters and respond()."""

import re
import time

from builtin_interfaces.msg import Time
import numpy as np
from push_interfaces.srv import PlanPush
from push_planner import conversions
from push_planner import registry
from push_planner.planner_node import params_from_values, PlannerNodeParams, respond
from push_planner.registry import GROUP, installed_policies
from push_planner.scene import Scene
from push_planner.synthetic import box_object, random_box_scene
import pytest

PARAMS = PlannerNodeParams()


def _request(scene=None, policy='', frame_id=None):
    request = PlanPush.Request(policy=policy)
    if scene is not None:
        request.scene = conversions.scene_msg_from_scene(scene, frame_id=frame_id)
    return request


def _respond(request, latest=None, params=PARAMS, seed=0):
    return respond(request, latest, params, np.random.default_rng(seed))


def _now():
    """A stamp of now (a latest scene must be fresh: max_scene_age)."""
    now = time.time_ns()
    return Time(sec=now // 10**9, nanosec=now % 10**9)


def test_defaults_match_the_contract():
    assert PARAMS.policy == 'boundary_shear'
    assert PARAMS.bin_frame == 'bin'
    assert PARAMS.bin_size == (0.40, 0.30, 0.10)
    assert PARAMS.pusher_size == (0.02, 0.02, 0.05)
    config = PARAMS.planner_config()
    assert config.pusher.depth == 0.02 and config.push_height == 0.015


@pytest.mark.parametrize('values, match', [
    ({'policy': 'shove'}, "expected policy one of .* got 'shove'"),
    ({'bin_size': [0.4, 0.3]}, 'expected bin_size as 3 positive lengths'),
    ({'pusher_size': [0.02, 0.02]}, r'expected pusher_size as \[depth, width, height\]'),
    ({'push_length': -0.1}, 'expected push_length > 0, got -0.1'),
    ({'bin_frame': ''}, "expected a non-empty bin_frame, got ''"),
    ({'collision_backend': 'ode'}, "collision_backend one of .*got 'ode'"),
])
def test_bad_parameters_are_rejected(values, match):
    with pytest.raises(ValueError, match=match):
        params_from_values(values, PARAMS)


def test_the_policy_parameter_accepts_every_installed_policy():
    for name in installed_policies():
        assert params_from_values({'policy': name}, PARAMS).policy == name
    with pytest.raises(ValueError) as err:
        params_from_values({'policy': 'shove'}, PARAMS)
    assert str(err.value) == f"expected policy one of {installed_policies()}, got 'shove'"


def test_a_policy_that_fails_to_load_fails_its_requests_naming_it(tmp_path, monkeypatch):
    info = tmp_path / 'broken_plugin-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: broken_plugin\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text(f'[{GROUP}]\nbroken = no_such_module_here:policy\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    registry.refresh()
    try:
        params = params_from_values({'policy': 'broken'}, PARAMS)
        response = _respond(_request(ONE), params=params)
        assert not response.success
        assert response.message.startswith("policy 'broken' (no_such_module_here:policy, "
                                           'from broken_plugin) failed to load: '
                                           'ModuleNotFoundError')
        assert _respond(_request(ONE, 'free_space'), params=params).success
    finally:
        monkeypatch.undo()
        registry.refresh()


def test_parameters_apply_as_a_whole():
    params = params_from_values({'policy': 'free_space', 'bin_size': [0.5, 0.4, 0.1],
                                 'unrelated': 1}, PARAMS)
    assert params.policy == 'free_space' and params.bin_size == (0.5, 0.4, 0.1)


def test_request_scene_and_default_policy():
    scene = Scene((box_object(0, [-0.03, 0.0], [0.03, 0.02], 0.04),
                   box_object(1, [0.03, 0.0], [0.03, 0.02], 0.04)))
    response = _respond(_request(scene))
    assert response.success, response.message
    assert response.push.policy == 'boundary_shear'
    assert response.push.header.frame_id == 'bin'
    assert abs(response.push.end.x - response.push.start.x) < 1e-9     # along the boundary
    assert 'boundary_shear: object' in response.message


@pytest.mark.parametrize('policy', ['quasi_random', 'boundary_shear', 'free_space',
                                    'max_clearance', 'cluster_diffusion', 'finger_clearance'])
def test_every_policy_answers(policy):
    scene = random_box_scene(10, np.random.default_rng(4))   # a heap every policy clears
    response = _respond(_request(scene, policy))
    assert response.success, response.message
    assert response.push.policy == policy
    assert response.push.object_id in scene.ids
    assert response.push.start.z == response.push.end.z == 0.015


def test_empty_request_scene_uses_latest():
    latest = conversions.scene_msg_from_scene(
        Scene((box_object(7, [0.15, 0.0], [0.02, 0.02], 0.04),)), stamp=_now())
    response = _respond(_request(policy='free_space'), latest=latest)
    assert response.success, response.message
    assert response.push.object_id == 7
    assert response.push.end.x < response.push.start.x                  # away from the wall


ONE = Scene((box_object(0, [0.0, 0.0], [0.02, 0.02], 0.04),))


@pytest.mark.parametrize('request_scene, policy, frame_id, latest, match', [
    (ONE, 'shove', None, None, "bad request: expected policy one of .* got 'shove'"),
    (None, '', None, None, 'got an empty request scene and no /perception/objects yet'),
    (None, '', None, 'empty', r'expected at least one object in the scene, got 0'),
    (ONE, '', 'phoxi_camera', None, "expected scene in frame 'bin', got frame "
                                    "'phoxi_camera'"),
])
def test_bad_requests_fail_with_a_named_reason(request_scene, policy, frame_id, latest,
                                               match):
    latest_msg = None
    if latest == 'empty':
        latest_msg = conversions.scene_msg_from_scene(ONE, stamp=_now())
        latest_msg.objects = []
    response = _respond(_request(request_scene, policy, frame_id), latest_msg)
    assert not response.success
    assert re.search(match, response.message), response.message


def test_one_object_boundary_shear_fails_with_reason():
    request = _request(Scene((box_object(0, [0.0, 0.0], [0.02, 0.02], 0.04),)))
    response = _respond(request)
    assert not response.success
    assert response.message == 'boundary_shear needs at least two objects, got 1'


def test_invalid_objects_fail_with_a_named_reason():
    request = _request(Scene((box_object(0, [0.0, 0.0], [0.02, 0.02], 0.04),
                              box_object(5, [0.1, 0.0], [0.02, 0.02], 0.04))))
    request.scene.objects[1].centroid.y = float('nan')
    response = _respond(request)
    assert not response.success and 'finite object 5 centroid' in response.message
    request.scene.objects[1].centroid.y = 0.0
    request.scene.objects[1].centroid.x = 0.9
    response = _respond(request)
    assert not response.success and 'object 5 centroid inside the bin' in response.message


def test_a_plans_note_reaches_the_response_message(monkeypatch):
    from push_planner import planner_node
    from push_planner.candidates import PushPlan
    note = '6 of 10 candidates predicted within lookahead_budget 10 s'
    plan = PushPlan(np.array([0.05, 0.0, 0.015]), np.array([0.1, 0.0, 0.015]), 0,
                    'boundary_shear', 0.5, note)
    monkeypatch.setattr(planner_node, 'plan_push', lambda *a: plan)
    response = _respond(_request(ONE))
    assert response.success and response.message.endswith(f'; {note}')
    assert PlannerNodeParams().planner_config().lookahead_budget == 10.0
    with pytest.raises(ValueError, match='lookahead_budget'):
        params_from_values({'lookahead_budget': 0.0}, PARAMS)
