"""Whole graph, real processes: /plan_push and /evaluate_grasps under faults (issue 13).

1. A streaming source (cloud_replay_node looping a recording, restamped) feeds
   segmentation_node; segmentation_node is killed: both services refuse the latest
   scene once it is older than max_scene_age, with its age, and /diagnostics says
   STALE; segmentation_node restarts: both answer again, on the new scene.
2. The bad scenes of issue 13 go to both services: each is refused by both with the
   same message, nodes alive. Parameters out of range are refused with a reason; a
   slow request does not hold up the node's parameter service.
"""

import json
import re
import time

from graph_utils import call_service, spin_until
from push_ros.conversions import stamp_ns_from_msg
import pytest

pytestmark = pytest.mark.ros_graph

DATA = __import__('pathlib').Path(__file__).resolve().parent / 'data'
RECORDING = 'separated_3'
MAX_AGE = 2.0          # the nodes' default max_scene_age


def _plan(node, scene=None, policy='free_space'):
    from push_interfaces.srv import PlanPush
    request = PlanPush.Request(policy=policy)
    if scene is not None:
        request.scene = scene
    return call_service(node, PlanPush, '/plan_push', request, timeout=20.0)


def _evaluate(node, scene=None, count=20):
    from push_interfaces.msg import SegmentedScene
    from push_interfaces.srv import EvaluateGrasps
    request = EvaluateGrasps.Request(scene=scene or SegmentedScene(), grasps_per_object=count)
    return call_service(node, EvaluateGrasps, '/evaluate_grasps', request, timeout=60.0)


def _until_answered(node, call, timeout=30.0):
    """``call(node)`` until it succeeds: a node can receive the scenes after the client."""
    deadline = time.monotonic() + timeout
    answer = call(node)
    while not answer.success and time.monotonic() < deadline:
        spin_until(node, lambda: False, 0.2)
        answer = call(node)
    return answer


def _diagnostics(node, name, predicate, timeout=15.0):
    """The first status of ``name`` on /diagnostics that satisfies ``predicate``."""
    from diagnostic_msgs.msg import DiagnosticArray
    seen = []

    def keep(msg):
        seen.extend(s for s in msg.status if s.name == name and predicate(s))
    sub = node.create_subscription(DiagnosticArray, '/diagnostics', keep, 10)
    try:
        spin_until(node, lambda: seen, timeout)
    finally:
        node.destroy_subscription(sub)
    return seen[0] if seen else None


def test_killed_perception_gives_stale_refusals_then_recovery(start_node, rclpy_node):
    from push_interfaces.msg import SegmentedScene
    truth = json.loads((DATA / f'{RECORDING}.json').read_text())
    common = {'bin_size': truth['bin_size']}
    planner = start_node('push_planner', 'planner_node', params=common)
    grasps = start_node('grasp_quality', 'grasp_quality_node', params=common)
    seg_params = dict(common, sensor_to_bin=truth['sensor_to_bin'],
                      sensor_frame=truth['frame_id'])
    segmentation = start_node('push_perception', 'segmentation_node', params=seg_params)
    start_node('push_perception', 'cloud_replay_node', params={
        'bag': str(DATA / RECORDING), 'rate': 5.0, 'loop': True, 'restamp': True})
    scenes = []
    rclpy_node.create_subscription(SegmentedScene, '/perception/objects', scenes.append, 10)
    assert spin_until(rclpy_node, lambda: len(scenes) >= 2, 60.0), 'no /perception/objects'
    # Streaming: the latest scene is fresh, both services answer from it.
    plan = _until_answered(rclpy_node, _plan)
    assert plan.success, plan.message
    assert plan.push.header.stamp.sec > 1_700_000_100     # restamped, not the recording's
    quality = _until_answered(rclpy_node, _evaluate)
    assert quality.success, quality.message

    segmentation.kill()
    segmentation.wait(timeout=10)
    killed = time.monotonic()
    count = len(scenes)
    spin_until(rclpy_node, lambda: False, MAX_AGE + 1.0)
    last = scenes[-1]
    assert len(scenes) <= count + 1                       # at most one was in flight
    for answer in (_plan(rclpy_node), _evaluate(rclpy_node)):
        assert not answer.success
        age = re.search(r'max_scene_age = 2 s old, got one ([0-9.]+) s old', answer.message)
        assert age, answer.message
        assert MAX_AGE < float(age.group(1)) < time.monotonic() - killed + 5.0
    # The request's own scene is still served as sent.
    assert _plan(rclpy_node, scene=last).success
    for name in ('planner_node: /plan_push', 'grasp_quality_node: /evaluate_grasps'):
        status = _diagnostics(rclpy_node, name, lambda s: s.level == b'\x03')
        assert status is not None, f'{name}: no STALE status on /diagnostics'
        assert re.match(r'latest scene is [0-9.]+ s old \(stale after 2 s\)', status.message)
        values = {v.key: v.value for v in status.values}
        assert 'got one' in values['last refusal'] and int(values['refused']) >= 1

    start_node('push_perception', 'segmentation_node', params=seg_params)
    last_ns = stamp_ns_from_msg(last.header.stamp)
    assert spin_until(rclpy_node,
                      lambda: stamp_ns_from_msg(scenes[-1].header.stamp) > last_ns, 60.0), \
        'no scene after segmentation_node restarted'
    fresh = _until_answered(rclpy_node, _plan)
    assert fresh.success, fresh.message
    assert stamp_ns_from_msg(fresh.push.header.stamp) > last_ns
    recovered = _until_answered(rclpy_node, _evaluate)
    assert recovered.success, recovered.message
    assert planner.poll() is None and grasps.poll() is None


def _observed_scene(n=2, spacing=0.08, rows=1):
    """``rows`` x ``n`` 3 cm boxes, ``spacing`` apart, as the camera sees them."""
    from grasp_quality import conversions, synthetic
    objects = [synthetic.box_object(0.03, (-0.1 + spacing * k, spacing * (r - (rows - 1) / 2),
                                           0.015))
               for r in range(rows) for k in range(n)]
    observed, _ = synthetic.observe_mesh_scene(objects)
    return conversions.scene_msg_from_observed(observed, 'bin')


def _shift(cluster, dx):
    from grasp_quality import conversions
    cluster.centroid.x += dx
    for p in cluster.footprint.points:
        p.x += dx
    pts = conversions.points_from_cloud_msg(cluster.points)
    pts[:, 0] += dx
    cluster.points = conversions.cloud_msg_from_points(pts, 'bin')


def _bad_scenes():
    cases = []

    def case(name, edit, match):
        scene = _observed_scene()
        edit(scene)
        cases.append((name, scene, match))

    # Object 1 stands at x = -0.02; the wall is at x = 0.20.
    case('grasp 30 cm outside', lambda s: _shift(s.objects[1], 0.52),
         'expected object 1 centroid inside the bin interior')
    case('footprint outside', lambda s: _shift(s.objects[1], 0.219),
         'expected object 1 footprint inside the bin')
    case('duplicate ids', lambda s: setattr(s.objects[1], 'id', 0),
         'expected unique object ids, got id 0 twice')
    case('NaN centroid', lambda s: setattr(s.objects[0].centroid, 'x', float('nan')),
         'expected finite object 0 centroid')
    case('inf height', lambda s: setattr(s.objects[0], 'height', float('inf')),
         'expected finite object 0 height >= 0, got inf')
    case('two-vertex footprint',
         lambda s: setattr(s.objects[0].footprint, 'points', s.objects[0].footprint.points[:2]),
         r'expected object 0 footprint of shape \(k, 2\) with k >= 3')

    def bowtie(s):
        pts = s.objects[0].footprint.points
        pts[0], pts[1] = pts[1], pts[0]
    case('self-intersecting footprint', bowtie,
         'expected a simple object 0 footprint polygon, got a self-intersecting ring')
    case('centroid outside its footprint', lambda s: setattr(s.objects[0].centroid, 'x', 0.0),
         'expected object 0 centroid inside its own footprint')
    case('too many objects', lambda s: s.objects.extend(_observed_scene(3, 0.06).objects[:2]),
         'expected at most max_objects = 3 objects in the scene, got 4')
    return cases


def _set_param(rclpy_node, node, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, int):
        pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    request = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
    return call_service(rclpy_node, SetParameters, f'/{node}/set_parameters',
                        request).results[0]


def _check_parameters_answer_during_a_slow_request(rclpy_node):
    """A slow request (24 nearly touching boxes x 1000 grasps) does not hold up the
    node's parameter service: the parameters answer while the evaluation still runs."""
    from push_interfaces.srv import EvaluateGrasps
    from rcl_interfaces.srv import GetParameters
    slow_client = rclpy_node.create_client(EvaluateGrasps, '/evaluate_grasps')
    params_client = rclpy_node.create_client(GetParameters,
                                             '/grasp_quality_node/get_parameters')
    assert spin_until(rclpy_node, lambda: slow_client.service_is_ready()
                      and params_client.service_is_ready(), 20.0)
    heavy = _observed_scene(8, 0.032, rows=3)
    slow = slow_client.call_async(EvaluateGrasps.Request(scene=heavy, grasps_per_object=1000))
    spin_until(rclpy_node, lambda: False, 0.5)
    asked = params_client.call_async(GetParameters.Request(names=['max_scene_age']))
    assert spin_until(rclpy_node, lambda: asked.done() or slow.done(), 120.0)
    assert asked.done() and not slow.done(), 'the parameters waited for the slow request'
    assert asked.result().values[0].double_value == pytest.approx(MAX_AGE)
    assert spin_until(rclpy_node, slow.done, 120.0)
    assert slow.result().success, slow.result().message
    assert '24 objects, 1000 grasps per object' in slow.result().message


def test_bad_scenes_and_parameters_are_refused_by_both(start_node, rclpy_node):
    params = {'max_objects': 3}
    planner = start_node('push_planner', 'planner_node', params=params)
    grasps = start_node('grasp_quality', 'grasp_quality_node', params=params)
    for name, scene, match in _bad_scenes():
        plan, quality = _plan(rclpy_node, scene), _evaluate(rclpy_node, scene)
        assert not plan.success and not quality.success, name
        assert re.search(match, plan.message), (name, plan.message)
        assert plan.message == quality.message, name       # one validation, one message
        assert quality.best_grasps == []
        last_refusal = quality.message
    assert planner.poll() is None and grasps.poll() is None
    good = _observed_scene()
    assert _plan(rclpy_node, good).success and _evaluate(rclpy_node, good).success
    for node, name, value, reason in [
            ('planner_node', 'n_directions', 100000, r'n_directions an integer in \[1, 64\]'),
            ('planner_node', 'resolution', 1e-9, r'resolution a number in \[0.001, 0.05\]'),
            ('planner_node', 'max_scene_age', -1.0, 'max_scene_age a number'),
            ('planner_node', 'max_objects', 'many', 'type'),
            ('grasp_quality_node', 'samples', 10**6, r'samples an integer in \[1, 1024\]'),
            ('grasp_quality_node', 'max_scene_age', float('nan'), 'max_scene_age a number'),
            ('grasp_quality_node', 'grasps_per_object', 5000, 'max_grasps_per_object = 1000')]:
        result = _set_param(rclpy_node, node, name, value)
        assert not result.successful, (node, name)
        assert re.search(reason, result.reason), result.reason
    assert _set_param(rclpy_node, 'grasp_quality_node', 'max_objects', 50).successful
    _check_parameters_answer_during_a_slow_request(rclpy_node)
    status = _diagnostics(rclpy_node, 'grasp_quality_node: /evaluate_grasps',
                          lambda s: s.message == 'no scene received yet')
    assert status is not None and status.level == b'\x03'
    values = {v.key: v.value for v in status.values}
    assert values['last refusal'] == last_refusal
    assert float(values['last processing time (ms)']) > 0.0
    assert planner.poll() is None and grasps.poll() is None
