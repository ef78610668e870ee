"""Composite-policy heap clearing: the push value table and a short closed loop."""

import numpy as np
import pandas as pd
from push_experiment import clearing
from push_experiment.config import StudyConfig
from push_experiment.rollout import StudyWorld
import pytest


def test_push_value_table_by_hand():
    rows = pd.DataFrame({'policy': ['a', 'a', 'a', 'b'],
                         'q_overall_before': [0.1, 0.2, 0.6, 0.3],
                         'q_overall_after': [0.5, 0.3, 0.7, 0.2]})
    table = clearing.push_value_table(rows)
    assert table['a'] == [pytest.approx(0.4), None, pytest.approx(0.7), None]
    assert table['b'] == [None, pytest.approx(0.2), None, None]
    assert clearing.push_value(table, 'a', 0.05) == pytest.approx(0.4)
    assert clearing.push_value(table, 'a', 1.0) == -np.inf


def test_clearing_tallies_add_up_and_pushes_only_when_worth_it():
    config = StudyConfig(n_objects_range=(3, 3), grasps_per_object=30, quality_samples=16)
    world = StudyWorld(config)
    try:
        never = {'boundary_shear': [0.0, 0.0, 0.0, 0.0]}      # a push never helps
        always = {'quasi_random': [1.0, 1.0, 1.0, 1.0]}       # a push always helps
        base = clearing.clear_heap(world.cell, 3, None, never, config)
        same = clearing.clear_heap(world.cell, 3, 'boundary_shear', never, config)
        pushy = clearing.clear_heap(world.cell, 3, 'quasi_random', always, config,
                                    max_actions=6)
    finally:
        world.close()
    assert base['pushes'] == 0 and base['actions'] == base['grasps']
    assert base['picks'] + base['left'] == base['n_objects'] == 3
    assert {k: v for k, v in same.items() if k != 'policy'} == {
        k: v for k, v in base.items() if k != 'policy'}
    assert pushy['pushes'] >= 1 and pushy['actions'] == pushy['grasps'] + pushy['pushes']
    assert 0.0 <= pushy['picks_per_action'] <= 1.0
    summary = clearing.summarize_clearing([base, pushy])
    assert summary['grasp_only']['picks_per_action'] == pytest.approx(
        base['picks'] / base['actions'])


@pytest.mark.slow_physics
def test_predicted_psi_pushes_only_when_the_forward_model_predicts_a_gain():
    config = StudyConfig(n_objects_range=(3, 3), grasps_per_object=30, quality_samples=16)
    world = StudyWorld(config)
    try:
        result = clearing.clear_heap(world.cell, 3, 'sim_lookahead', {}, config,
                                     max_actions=4, psi='predicted')
        # No push is predicted to beat 1e9 times the heap's own predicted Q_o* (> 0
        # here): the loop then grasps exactly as grasping alone does (same seeds).
        strict = clearing.clear_heap(world.cell, 3, 'sim_lookahead', {}, config,
                                     max_actions=2, psi='predicted', push_factor=1e9)
        alone = clearing.clear_heap(world.cell, 3, None, {}, config, max_actions=2)
        with pytest.raises(ValueError, match='psi'):
            clearing.clear_heap(world.cell, 3, 'sim_lookahead', {}, config, psi='oracle')
        with pytest.raises(ValueError, match='predicted'):
            clearing.clear_heap(world.cell, 3, 'boundary_shear', {}, config, psi='predicted')
    finally:
        world.close()
    assert result['policy'] == 'sim_lookahead (predicted Psi_p)'
    assert result['actions'] == result['grasps'] + result['pushes'] <= 4
    assert result['picks'] + result['left'] == result['n_objects']
    assert strict['pushes'] == 0
    assert {k: v for k, v in strict.items() if k != 'policy'} == {
        k: v for k, v in alone.items() if k != 'policy'}


def test_predicted_push_value_compares_like_with_like():
    from push_planner.policies import plan_push
    from push_planner.scene import BinGeometry, PlannerConfig, Scene, SceneObject
    import trimesh
    objects = []
    for i, (x, y) in enumerate([(0.0, 0.0), (0.041, 0.0), (0.0, 0.041)]):
        mesh = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
        mesh.apply_translation([x, y, 0.02])
        objects.append(SceneObject(id=i, centroid=[x, y, 0.02],
                                   footprint=np.asarray(mesh.vertices)[:, :2], height=0.04,
                                   mesh=mesh))
    scene = Scene(tuple(objects), BinGeometry((0.40, 0.30, 0.10)))
    push = plan_push(scene, 'sim_lookahead', PlannerConfig(), np.random.default_rng(0))
    psi_p, psi_g = clearing.predicted_push_value(scene, push)
    assert psi_p == push.score
    from push_lookahead.policies import simulated_quality
    assert psi_g == simulated_quality(scene, np.tile(np.eye(4), (3, 1, 1)))


def test_push_factor_asks_a_push_to_pay_for_its_action():
    config = StudyConfig(n_objects_range=(3, 3), grasps_per_object=30, quality_samples=16)
    world = StudyWorld(config)
    try:
        always = {'quasi_random': [1.0, 1.0, 1.0, 1.0]}
        paper = clearing.clear_heap(world.cell, 3, 'quasi_random', always, config,
                                    max_actions=6)
        # Psi_p = 1 exceeds 1e9 * Psi_g only where no grasp is possible (Q_o* = 0).
        strict = clearing.clear_heap(world.cell, 3, 'quasi_random', always, config,
                                     max_actions=6, push_factor=1e9)
        with pytest.raises(ValueError, match='push_factor'):
            clearing.clear_heap(world.cell, 3, 'quasi_random', always, config, push_factor=0)
    finally:
        world.close()
    assert strict['policy'] == 'quasi_random (push if Psi_p > 1e+09 Psi_g)'
    assert strict['pushes'] < paper['pushes']
    assert strict['actions'] == strict['grasps'] + strict['pushes']
