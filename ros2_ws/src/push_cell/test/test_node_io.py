"""cell_cycle_node's message side of the contact check: an ObjectCluster's points and a
PushAction's ends as push_cell.cycle.push_contact_points takes them (no graph needed)."""

import numpy as np
from push_cell.cell_cycle_node import push_ends, target_points
from push_cell.cycle import push_contact_points
from push_interfaces.msg import ObjectCluster, PushAction, SegmentedScene
from push_perception.conversions import cloud_msg_from_points
import pytest


def cluster(object_id, points):
    return ObjectCluster(id=object_id, num_points=len(points),
                         points=cloud_msg_from_points(np.asarray(points, np.float32), 'bin'))


def test_the_targets_points_and_the_push_ends_feed_the_contact_check():
    near = [[0.05, 0.0, 0.03], [0.06, 0.0, 0.03], [0.07, 0.005, 0.03]]
    far = [[0.05, 0.1, 0.03]]
    scene = SegmentedScene(objects=[cluster(4, far), cluster(7, near)])
    push = PushAction(object_id=7)
    push.start.x, push.start.z = 0.0, 0.015
    push.end.x, push.end.z = 0.1, 0.015
    start, end, target = push_ends(push)
    assert (start, end, target) == ((0.0, 0.0, 0.015), (0.1, 0.0, 0.015), 7)
    points = target_points(scene, target)
    np.testing.assert_allclose(points, near, atol=1e-7)
    assert push_contact_points(points, start, end, (0.02, 0.02, 0.05)) == 3
    # No object with the push's id (-1: no target): every object's points.
    assert len(target_points(scene, -1)) == 4
    assert target_points(SegmentedScene(), -1).shape == (0, 3)


def test_an_unreadable_cloud_is_a_value_error():
    broken = cluster(1, [[0.0, 0.0, 0.03]])
    broken.points.point_step = 5
    with pytest.raises(ValueError):
        target_points(SegmentedScene(objects=[broken]), 1)


def test_a_non_finite_quality_or_score_is_a_named_step_error():
    """NaN from /evaluate_grasps or /plan_push: a StepError naming the service, not a
    ValueError deep in the decision rules (inf is a paper-literal ratio score)."""
    from types import SimpleNamespace
    from push_cell.cell_cycle_node import CellCycleNode, StepError
    from push_interfaces.msg import Grasp
    from push_interfaces.srv import EvaluateGrasps, PlanPush

    def node(answer):
        return SimpleNamespace(_call=lambda client, request, name: answer, _action=None,
                               evaluate_client=None, plan_client=None, last_quality=0.0,
                               params=SimpleNamespace(grasps_per_object=10))
    good = EvaluateGrasps.Response(success=True, overall_quality=0.5,
                                   best_grasps=[Grasp(quality=0.5)])
    assert CellCycleNode.evaluate(node(good), SegmentedScene()).q_overall == 0.5
    for overall, grasp in ((float('nan'), 0.5), (0.5, float('nan')), (float('inf'), 0.5)):
        bad = EvaluateGrasps.Response(success=True, overall_quality=overall,
                                      best_grasps=[Grasp(quality=grasp)])
        with pytest.raises(StepError, match='/evaluate_grasps answered a non-finite'):
            CellCycleNode.evaluate(node(bad), SegmentedScene())
    plan = PlanPush.Response(success=True, push=PushAction(score=float('inf')))
    assert CellCycleNode.plan(node(plan), SegmentedScene(), 'p').score == float('inf')
    plan.push.score = float('nan')
    with pytest.raises(StepError, match='/plan_push answered a push of score NaN'):
        CellCycleNode.plan(node(plan), SegmentedScene(), 'p')
