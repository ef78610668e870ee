"""The study's own policy, finger_clearance, on hand-built scenes."""

import numpy as np
from push_experiment import policies
from push_planner.policies import plan_push, PushPlan
from push_planner.scene import BinGeometry, PlannerConfig, Scene, SceneObject
import pytest


def box(obj_id, x, y, half=0.02):
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return SceneObject(id=obj_id, centroid=[x, y, 0.02], footprint=corners + [x, y],
                       height=0.04)


def test_footprint_gaps_by_hand():
    half = np.array([0.2, 0.15])
    a, b = box(0, 0.0, 0.0), box(1, 0.05, 0.0)      # 10 mm apart
    c = box(2, -0.17, 0.0)                          # 10 mm from the -x wall
    gaps = policies.footprint_gaps([a.footprint, b.footprint, c.footprint], half)
    np.testing.assert_allclose(gaps, [0.01, 0.01, 0.01], atol=1e-6)  # float32 hulls
    assert policies.footprint_gaps([a.footprint], half) == pytest.approx([0.13], abs=1e-6)


def test_registered_in_push_planner():
    assert 'finger_clearance' in policies.registered_policies()
    assert {'quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
            'cluster_diffusion'} <= set(policies.registered_policies())


def test_separates_two_touching_boxes_without_shoving_them_into_a_third():
    scene = Scene((box(0, 0.0, 0.0), box(1, 0.04, 0.0), box(2, 0.10, 0.0)),
                  BinGeometry((0.40, 0.30, 0.10)))
    push = plan_push(scene, 'finger_clearance', PlannerConfig(), np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'finger_clearance'
    assert push.score > 0
    moved = {o.id: o for o in scene.objects}[push.object_id]
    travel = np.linalg.norm(push.end[:2] - push.start[:2]) - PlannerConfig().approach_clearance
    after = [o.footprint + (push.direction * travel if o.id == push.object_id else 0.0)
             for o in scene.objects]
    half = scene.bin.half_extents
    before = policies.footprint_gaps([o.footprint for o in scene.objects], half)
    gained = policies.footprint_gaps(after, half)
    assert np.minimum(gained, 0.02).sum() > np.minimum(before, 0.02).sum() + 0.01
    assert gained.min() > 0.0                        # nothing was shoved into contact
    assert moved.id in (0, 1, 2)


def mesh_box(obj_id, x, y, size=(0.04, 0.04, 0.04)):
    import trimesh
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation([x, y, size[2] / 2])
    return SceneObject(id=obj_id, centroid=[x, y, size[2] / 2],
                       footprint=np.asarray(mesh.vertices)[:, :2], height=size[2], mesh=mesh)


def test_quality_lookahead_picks_the_push_with_the_best_predicted_quality():
    scene = Scene((mesh_box(0, 0.0, 0.0), mesh_box(1, 0.041, 0.0), mesh_box(2, 0.0, 0.041)),
                  BinGeometry((0.40, 0.30, 0.10)))
    push = plan_push(scene, 'quality_lookahead', PlannerConfig(), np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'quality_lookahead'
    assert 0.0 <= push.score <= 1.0
    assert np.all(np.abs(push.end[:2]) <= scene.bin.half_extents)
    # The prediction moves only the target: no shift reproduces the scene's own quality.
    q_now = policies.predicted_quality(scene, 0, np.zeros(2))
    assert q_now == policies.predicted_quality(scene, 1, np.zeros(2))
    flat = Scene((box(0, 0.0, 0.0), box(1, 0.05, 0.0)), BinGeometry((0.40, 0.30, 0.10)))
    failure = plan_push(flat, 'quality_lookahead', PlannerConfig(), np.random.default_rng(0))
    assert 'ground-truth meshes' in failure.reason
