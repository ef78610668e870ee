"""planner_node intake without a graph: freshness, the shared scene check, limits,
parameter ranges (issue 13)."""

import time

from builtin_interfaces.msg import Time
import numpy as np
from push_interfaces.srv import PlanPush
from push_planner import conversions
from push_planner.planner_node import params_from_values, PlannerNodeParams, respond
from push_planner.scene import Scene
from push_planner.synthetic import box_object, random_box_scene
import pytest

PARAMS = PlannerNodeParams()
S = 10**9


def _stamp(ns):
    return Time(sec=ns // S, nanosec=ns % S)


def _heap(stamp_ns=0, n=6):
    return conversions.scene_msg_from_scene(random_box_scene(n, np.random.default_rng(4)),
                                            stamp=_stamp(stamp_ns))


def _plan(request_scene=None, latest=None, policy='free_space', now_ns=None, params=PARAMS):
    request = PlanPush.Request(policy=policy)
    if request_scene is not None:
        request.scene = request_scene
    return respond(request, latest, params, np.random.default_rng(0), now_ns)


def test_fresh_latest_scene_is_used_stale_one_refused_with_its_age():
    now = time.time_ns()
    fresh = _plan(latest=_heap(now - S // 2), now_ns=now)
    assert fresh.success, fresh.message
    stale = _plan(latest=_heap(now - 21 * S), now_ns=now)
    assert not stale.success
    assert stale.message == ('bad request: expected a latest scene at most max_scene_age = '
                             '2 s old, got one 21.000 s old (no new /perception/objects '
                             'since); send the scene in the request or restore perception')
    # An old empty latest scene is stale, not evidence of an empty bin.
    empty = _heap(now - 30 * S)
    empty.objects = []
    assert 'got one 30.000 s old' in _plan(latest=empty, now_ns=now).message
    longer = params_from_values({'max_scene_age': 30.0}, PARAMS)
    assert _plan(latest=_heap(now - 21 * S), now_ns=now, params=longer).success


def test_request_scene_is_planned_as_sent_whatever_its_stamp():
    now = time.time_ns()
    for stamp in (0, now - 3600 * S, now + 3600 * S):
        answer = _plan(request_scene=_heap(stamp), latest=_heap(now - 100 * S), now_ns=now)
        assert answer.success, answer.message


def test_unstamped_and_future_latest_scenes_are_refused():
    now = time.time_ns()
    assert 'got header.stamp 0 (its age is unknown)' in _plan(latest=_heap(0),
                                                              now_ns=now).message
    assert 'stamped 10.000 s in the future' in _plan(latest=_heap(now + 10 * S),
                                                     now_ns=now).message
    assert _plan(latest=_heap(now + S // 10), now_ns=now).success     # within clock skew


def _pair():
    return conversions.scene_msg_from_scene(Scene((
        box_object(0, [-0.05, 0.0], [0.02, 0.02], 0.04),
        box_object(1, [0.05, 0.0], [0.02, 0.02], 0.04))))


@pytest.mark.parametrize('policy', ['boundary_shear', 'free_space', 'max_clearance',
                                    'quasi_random', 'cluster_diffusion'])
def test_centroid_outside_its_footprint_is_refused_not_an_internal_error(policy):
    scene = _pair()
    scene.objects[0].centroid.x = 0.15          # footprint stays at x = -0.05
    answer = _plan(scene, policy=policy)
    assert not answer.success
    assert answer.message.startswith('bad request: expected object 0 centroid inside its '
                                     'own footprint (tolerance 0.002 m), got it 0.1800 m')


def test_shared_refusals():
    dup = _pair()
    dup.objects[1].id = 0
    assert _plan(dup).message == 'bad request: expected unique object ids, got id 0 twice'
    bowtie = _pair()
    pts = bowtie.objects[1].footprint.points
    pts[1], pts[2] = pts[2], pts[1]
    assert 'expected a simple object 1 footprint polygon' in _plan(bowtie).message
    wall = _pair()
    for p in wall.objects[1].footprint.points:
        p.x += 0.30
    wall.objects[1].centroid.x += 0.14          # centroid inside, footprint past the wall
    assert 'expected object 1 footprint inside the bin' in _plan(wall).message
    inf = _pair()
    inf.objects[0].height = float('inf')
    assert 'expected finite object 0 height >= 0, got inf' in _plan(inf).message


def test_limits_refuse_large_scenes():
    few = params_from_values({'max_objects': 5}, PARAMS)
    answer = _plan(_heap(n=6), params=few)
    assert answer.message == ('bad request: expected at most max_objects = 5 objects in the '
                              'scene, got 6')
    points = params_from_values({'max_points': 100}, PARAMS)
    scene = _pair()
    scene.objects[0].points.width = 101
    scene.objects[0].points.height = 1
    assert 'expected at most max_points = 100 points in all objects together, got 101' in \
        _plan(scene, params=points).message


@pytest.mark.parametrize('values, match', [
    ({'n_directions': 100000}, r'expected n_directions an integer in \[1, 64\]'),
    ({'resolution': 1e-9}, r'expected resolution a number in \[0.001, 0.05\]'),
    ({'bin_size': [5.0, 5.0, 0.1], 'resolution': 0.001},
     r'expected bin_size / resolution <= 4000 pixels per side, got 5000'),
    ({'max_scene_age': 0.0}, r'expected max_scene_age a number in \[0.01, 3600\], got 0.0'),
    ({'max_scene_age': float('nan')}, 'expected max_scene_age a number'),
    ({'max_objects': 0}, r'expected max_objects an integer in \[1, 500\], got 0'),
    ({'max_points': -1}, 'expected max_points an integer'),
    ({'push_height': 2.0}, r'expected push_height a number in \[0, 1\]'),
    ({'seed': -1}, 'expected seed an integer'),
])
def test_parameter_ranges(values, match):
    with pytest.raises(ValueError, match=match):
        params_from_values(values, PARAMS)


def test_scene_data_message():
    msg = _heap(123 * S + 4)
    msg.objects[0].points.width, msg.objects[0].points.height = 7, 3
    data = conversions.scene_data_from_msg(msg)
    assert data.stamp_ns == 123 * S + 4 and data.frame_id == 'bin'
    assert [o.id for o in data.objects] == [o.id for o in msg.objects]
    assert data.objects[0].num_points == 21 and data.objects[0].points is None
    first = msg.objects[0]
    assert data.objects[0].centroid.tolist() == [first.centroid.x, first.centroid.y,
                                                 first.centroid.z]
    assert data.objects[0].footprint.shape == (len(first.footprint.points), 2)
