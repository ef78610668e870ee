"""Whole graph: the installed planner_node over real DDS, with and without perception.

1. Scenes in the request: every policy answers with a safe push, the plugins of other
   packages (sim_lookahead), finger_clearance and the paper-literal ``<policy>_paper``
   five (the same pushes as in-process) included from a plain start; bad
   requests get ``success=false`` with a message naming the problem (an unknown
   policy: the installed ones) and the node keeps serving.
2. replay -> segmentation_node -> planner_node: requests with an empty scene are
   planned on the latest ``/perception/objects`` of the recordings in tests/data, by
   the paper's five, ours and the paper-literal five.
"""

import json
import math
import pathlib
import re
import time

from graph_utils import call_service, ServiceClient, spin_until
import numpy as np
import pytest
import shapely
from shapely import affinity

pytestmark = pytest.mark.ros_graph

DATA = pathlib.Path(__file__).resolve().parent / 'data'
POLICIES = ['quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
            'cluster_diffusion']
PUSHER = (0.02, 0.02)          # depth along the push, width (docs/CONVENTIONS.md)
PUSH_HEIGHT = 0.015
HALF = (0.20, 0.15)


def _request(policy='', scene=None):
    from push_interfaces.srv import PlanPush
    request = PlanPush.Request(policy=policy)
    if scene is not None:
        request.scene = scene
    return request


def _plan(node, policy='', scene=None, timeout=30.0):
    """One request on a new client, retried if its answer is lost: for policies that
    do not draw from the node's generator (a retry gives the same answer)."""
    from push_interfaces.srv import PlanPush
    return call_service(node, PlanPush, '/plan_push', _request(policy, scene),
                        timeout=timeout)


def _drawing_client(node, scene):
    """A kept /plan_push client for requests that draw from the node's generator.

    Such a request must reach the node exactly once (a retried quasi-random request
    draws again and shifts the sequence), so the client is warmed up first with a
    boundary_shear request, which draws nothing and may be retried; its later answers
    are not lost to discovery (graph_utils.ServiceClient).
    """
    from push_interfaces.srv import PlanPush
    client = ServiceClient(node, PlanPush, '/plan_push')
    assert client.call(_request('boundary_shear', scene)).success
    return client


def _heap_msg(seed=4, n=10):
    from push_planner.conversions import scene_msg_from_scene
    from push_planner.synthetic import random_box_scene
    return scene_msg_from_scene(random_box_scene(n, np.random.default_rng(seed)))


def _sweep(push, length=None):
    """Independent shapely model of the closed jaws swept from start to end."""
    dx, dy = push.end.x - push.start.x, push.end.y - push.start.y
    length = math.hypot(dx, dy) if length is None else length
    rect = shapely.box(-PUSHER[0] / 2, -PUSHER[1] / 2, length + PUSHER[0] / 2, PUSHER[1] / 2)
    rect = affinity.rotate(rect, math.degrees(math.atan2(dy, dx)), origin=(0, 0))
    return affinity.translate(rect, push.start.x, push.start.y)


def _check_safe(push, scene_msg):
    """Inside the bin, start clear of every object, sweep clear of all but the target."""
    interior = shapely.box(-HALF[0], -HALF[1], HALF[0], HALF[1]).buffer(1e-6)
    sweep, start = _sweep(push), _sweep(push, length=0.0)
    assert interior.contains(sweep)
    assert push.start.z == pytest.approx(PUSH_HEIGHT) and push.end.z == push.start.z
    for obj in scene_msg.objects:
        if obj.height <= PUSH_HEIGHT:
            continue
        polygon = shapely.Polygon([(p.x, p.y) for p in obj.footprint.points]).convex_hull
        assert not start.intersects(polygon), f'start inside object {obj.id}'
        if obj.id != push.object_id:
            assert not sweep.intersects(polygon), f'sweeps through object {obj.id}'


@pytest.fixture(scope='module')
def planner(module_ros_env, module_rclpy_node):
    """(process, client node) of one planner_node with its defaults, shared by the tests
    that only call /plan_push with request scenes (no parameter change, no topic)."""
    return module_ros_env.start('push_planner', 'planner_node'), module_rclpy_node


def test_every_policy_plans_request_scenes(planner):
    proc, rclpy_node = planner
    scene = _heap_msg()
    ids = [o.id for o in scene.objects]
    for policy in POLICIES:
        response = _plan(rclpy_node, policy, scene)
        assert response.success, f'{policy}: {response.message}'
        assert response.push.policy == policy
        assert response.push.header.frame_id == 'bin'
        assert response.push.object_id in ids
        _check_safe(response.push, scene)
    # Empty policy = the node's 'policy' parameter (default boundary_shear).
    assert _plan(rclpy_node, '', scene).push.policy == 'boundary_shear'
    assert proc.poll() is None


# Policies beyond the paper's five, found by entry point (push_planner.registry):
# finger_clearance is push_planner's own, sim_lookahead push_lookahead's plugin.
PROJECT_POLICIES = ['finger_clearance', 'sim_lookahead', 'quality_lookahead']


def test_plain_start_serves_finger_clearance_and_the_lookahead_plugins(planner):
    proc, rclpy_node = planner
    scene = _heap_msg(seed=4, n=6)
    ids = [o.id for o in scene.objects]
    for policy in PROJECT_POLICIES:
        # sim_lookahead simulates about ten candidate pushes three times: seconds.
        response = _plan(rclpy_node, policy, scene, timeout=180.0)
        assert response.success, f'{policy}: {response.message}'
        assert response.push.policy == policy
        assert response.push.object_id in ids
        _check_safe(response.push, scene)
        if policy.endswith('_lookahead'):
            # A predicted grasp quality Q_o* in [0, 1] (segmented input: footprint prisms).
            assert 0.0 <= response.push.score <= 1.0
    unknown = _plan(rclpy_node, 'shove', scene)
    assert not unknown.success
    listed = re.fullmatch(r"bad request: expected policy one of \[(.*)\], got 'shove'",
                          unknown.message)
    assert listed, unknown.message
    names = [n.strip(" '") for n in listed.group(1).split(',')]
    assert set(POLICIES + PROJECT_POLICIES) <= set(names)
    assert names == sorted(names)
    assert proc.poll() is None


def test_a_sim_lookahead_node_starts_its_helpers_before_the_first_request(
        ros_env, rclpy_node):
    # Set-up that would fall on the first plan runs at start (registry.prepare_policy).
    proc = ros_env.start('push_planner', 'planner_node', params={'policy': 'sim_lookahead'})
    assert spin_until(rclpy_node, lambda: "policy 'sim_lookahead' prepared" in
                      ros_env.log_text(proc), 60.0), ros_env.log_text(proc)[-2000:]
    assert '1 helper process started' in ros_env.log_text(proc)
    scene = _heap_msg(seed=4, n=3)
    response = _plan(rclpy_node, '', scene, timeout=180.0)     # '' = the node's policy
    assert response.success, response.message
    assert response.push.policy == 'sim_lookahead'
    _check_safe(response.push, scene)
    assert proc.poll() is None


# Section V as the paper states it (push_planner.paper_policies); quasi_random_paper is
# clipped to the bin but not collision-checked by itself: the node checks its draw and
# refuses one that is not safe (``not sent to a robot``).
PAPER_POLICIES = ['quasi_random_paper', 'boundary_shear_paper', 'free_space_paper',
                  'max_clearance_paper', 'cluster_diffusion_paper']


def test_plain_start_serves_the_paper_literal_policies(start_node, rclpy_node):
    from push_planner.candidates import plan_problem
    from push_planner.planner_node import intake, PlannerNodeParams
    from push_planner.policies import plan_push
    proc = start_node('push_planner', 'planner_node', params={'seed': 5})
    scene = _heap_msg(seed=4, n=8)
    params = PlannerNodeParams(seed=5)
    expected_rng = np.random.default_rng(5)         # the node's generator, in step
    client = _drawing_client(rclpy_node, scene)
    for policy in PAPER_POLICIES:
        response = client.call(_request(policy, scene), retries=0)
        # The node's push is the in-process plan on the same message's scene.
        plan = plan_push(intake(scene, params), policy, params.planner_config(), expected_rng)
        if policy == 'quasi_random_paper' and not response.success:
            problem = plan_problem(intake(scene, params), params.planner_config(), plan)
            assert problem is not None and problem in response.message, response.message
            assert 'not sent to a robot' in response.message
            continue
        assert response.success, f'{policy}: {response.message}'
        push = response.push
        assert push.policy == policy and push.header.frame_id == 'bin'
        assert plan.object_id == push.object_id
        assert [push.start.x, push.start.y, push.start.z] == plan.start.tolist()
        assert [push.end.x, push.end.y, push.end.z] == plan.end.tolist()
        assert push.score == plan.score
        _check_safe(push, scene)     # quasi_random_paper's too: the node checked it
    client.close()
    one = _heap_msg(seed=4, n=1)
    for policy in ('boundary_shear_paper', 'free_space_paper'):
        response = _plan(rclpy_node, policy, one)
        assert not response.success
        assert response.message == f'{policy} needs at least two objects, got 1'
    assert proc.poll() is None


def test_same_seed_same_quasi_random_pushes(start_node, rclpy_node):
    scene = _heap_msg()

    def three_pushes():
        with _drawing_client(rclpy_node, scene) as client:
            return [client.call(_request('quasi_random', scene), retries=0).push
                    for _ in range(3)]

    first = start_node('push_planner', 'planner_node', params={'seed': 7})
    pushes = three_pushes()
    first.send_signal(2)
    first.wait(timeout=10)
    spin_until(rclpy_node, lambda: False, 1.0)
    start_node('push_planner', 'planner_node', params={'seed': 7})
    again = three_pushes()
    assert [(p.start.x, p.start.y, p.end.x, p.end.y, p.object_id) for p in pushes] == [
        (p.start.x, p.start.y, p.end.x, p.end.y, p.object_id) for p in again]
    assert len({(p.start.x, p.start.y) for p in pushes}) > 1     # a sequence, not a constant


def test_bad_requests_fail_and_node_keeps_serving(planner):
    from push_planner.conversions import scene_msg_from_scene
    from push_planner.scene import Scene
    from push_planner.synthetic import box_object
    proc, rclpy_node = planner
    good = _heap_msg()
    one = scene_msg_from_scene(Scene((box_object(3, [0.0, 0.0], [0.02, 0.02], 0.04),)))
    other_frame = _heap_msg()
    other_frame.header.frame_id = 'phoxi_camera'
    nan_scene = _heap_msg()
    nan_scene.objects[2].centroid.x = float('nan')
    outside = _heap_msg()
    outside.objects[1].centroid.x = 0.5
    flat = _heap_msg()
    flat.objects[0].footprint.points = flat.objects[0].footprint.points[:2]
    cases = [
        ('shove', good, "expected policy one of .*got 'shove'"),
        ('free_space', None, 'no /perception/objects yet'),
        ('boundary_shear', one, 'boundary_shear needs at least two objects, got 1'),
        ('cluster_diffusion', one, 'cluster_diffusion needs at least two objects, got 1'),
        ('free_space', other_frame, "expected scene in frame 'bin', got frame 'phoxi_camera'"),
        ('max_clearance', nan_scene, f'finite object {nan_scene.objects[2].id} centroid'),
        ('max_clearance', outside, f'object {outside.objects[1].id} centroid inside the bin'),
        ('free_space', flat, f'object {flat.objects[0].id} footprint of shape'),
    ]
    for policy, scene, match in cases:
        response = _plan(rclpy_node, policy, scene)
        assert not response.success, (policy, match)
        assert re.search(match, response.message), response.message
        assert proc.poll() is None, 'planner_node died'
    assert _plan(rclpy_node, 'free_space', good).success


def test_no_collision_free_push_fails_with_reason(start_node, rclpy_node):
    from push_planner.conversions import scene_msg_from_scene
    from push_planner.scene import BinGeometry, Scene
    from push_planner.synthetic import box_object
    start_node('push_planner', 'planner_node', params={'bin_size': [0.10, 0.06, 0.10]})
    packed = scene_msg_from_scene(Scene((box_object(0, [-0.025, 0.0], [0.025, 0.03], 0.04),
                                         box_object(1, [0.025, 0.0], [0.025, 0.03], 0.04)),
                                        BinGeometry((0.10, 0.06, 0.10))))
    for policy in POLICIES:
        response = _plan(rclpy_node, policy, packed)
        assert not response.success
        assert 'no collision-free push among' in response.message, response.message


def test_marker_arrow_matches_the_push(planner):
    from visualization_msgs.msg import Marker, MarkerArray
    _, rclpy_node = planner
    received = []
    sub = rclpy_node.create_subscription(MarkerArray, '/planner/markers', received.append, 10)
    # The shared node is up already: its marker of this plan reaches a matched subscription.
    assert spin_until(rclpy_node, lambda: sub.get_publisher_count() > 0, 30.0)
    response = _plan(rclpy_node, 'max_clearance', _heap_msg())
    assert response.success
    assert spin_until(rclpy_node, lambda: received, 10.0)
    rclpy_node.destroy_subscription(sub)
    arrow = [m for m in received[-1].markers if m.action == Marker.ADD][0]
    assert arrow.type == Marker.ARROW and arrow.header.frame_id == 'bin'
    assert (arrow.points[0].x, arrow.points[1].y) == (response.push.start.x,
                                                      response.push.end.y)


def test_parameter_changes_are_validated(start_node, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    start_node('push_planner', 'planner_node')

    def set_policy(name):
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=name)
        request = SetParameters.Request(parameters=[Parameter(name='policy', value=value)])
        return call_service(rclpy_node, SetParameters, '/planner_node/set_parameters',
                            request).results[0]

    rejected = set_policy('shove')
    assert not rejected.successful and "got 'shove'" in rejected.reason
    assert _plan(rclpy_node, '', _heap_msg()).push.policy == 'boundary_shear'
    assert set_policy('free_space').successful
    assert _plan(rclpy_node, '', _heap_msg()).push.policy == 'free_space'
    assert set_policy('finger_clearance').successful     # any installed policy
    assert _plan(rclpy_node, '', _heap_msg()).push.policy == 'finger_clearance'


def _collect_latest(node, scenes):
    from push_interfaces.msg import SegmentedScene
    return node.create_subscription(SegmentedScene, '/perception/objects',
                                    lambda m: scenes.append(m), 10)


# clutter_6's only cluster (Section V: centroids within 0.10 m) is a touching pair:
# pushing either away from the other needs the jaws between them, so cluster
# diffusion rightly finds no collision-free push there.
MAY_FAIL = {'separated_3': set(), 'clutter_6': {'cluster_diffusion'}}


@pytest.mark.parametrize('name', ['separated_3', 'clutter_6'])
def test_replay_segmentation_planner_chain(name, start_node, rclpy_node):
    truth = json.loads((DATA / f'{name}.json').read_text())
    start_node('push_planner', 'planner_node', params={'bin_size': truth['bin_size']})
    start_node('push_perception', 'segmentation_node',
               params={'sensor_to_bin': truth['sensor_to_bin'],
                       'bin_size': truth['bin_size'], 'sensor_frame': truth['frame_id']})
    scenes = []
    _collect_latest(rclpy_node, scenes)
    # restamp: the recordings' stamps are from 2023, and a latest scene older than the
    # planner's max_scene_age is refused.
    start_node('push_perception', 'cloud_replay_node',
               params={'bag': str(DATA / name), 'rate': 5.0, 'loop': True, 'restamp': True})
    assert spin_until(rclpy_node, lambda: len(scenes) >= 2, 60.0), 'no /perception/objects'
    # This client may see scenes before the planner's own subscription has matched.
    deadline = time.monotonic() + 30.0
    while 'no /perception/objects yet' in _plan(rclpy_node, 'quasi_random').message:
        assert time.monotonic() < deadline, 'the planner got no /perception/objects'
        spin_until(rclpy_node, lambda: False, 0.2)
    answered = {}
    for policy in POLICIES + PAPER_POLICIES:
        response = _plan(rclpy_node, policy)
        if policy in MAY_FAIL[name] and not response.success:
            assert 'no collision-free push among' in response.message, response.message
            continue
        if policy == 'quasi_random_paper' and not response.success:
            assert 'not sent to a robot' in response.message, response.message
            continue
        assert response.success, f'{policy}: {response.message}'
        # The planner used one of the scenes published so far (replay loops, ids are
        # per frame): the target exists in it and the push is safe in it.
        # The planner may have received that scene before this client: wait for it.
        stamp = response.push.header.stamp
        spin_until(rclpy_node, lambda: any(s.header.stamp == stamp for s in scenes), 10.0)
        used = [s for s in scenes if s.header.stamp == stamp]
        assert used, 'push stamp is not the stamp of a published scene'
        assert response.push.object_id in [o.id for o in used[-1].objects]
        _check_safe(response.push, used[-1])
        answered[policy] = response.push
    refused = {'quasi_random_paper'} - set(answered)   # its one draw may be unsafe
    assert set(POLICIES + PAPER_POLICIES) - MAY_FAIL[name] - refused <= set(answered)


def test_installed_params_file_starts_the_node(start_node, rclpy_node):
    config = (pathlib.Path(__file__).resolve().parents[1] / 'ros2_ws' / 'install'
              / 'push_planner' / 'share' / 'push_planner' / 'config' / 'planner.yaml')
    start_node('push_planner', 'planner_node', '--params-file', str(config),
               '-p', 'policy:=free_space')
    response = _plan(rclpy_node, '', _heap_msg())
    assert response.success, response.message
    assert response.push.policy == 'free_space'
