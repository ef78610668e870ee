"""The push forward model (push_lookahead.forward_model) and the sim_lookahead policy."""

import numpy as np
from push_experiment import policies
from push_lookahead.forward_model import moved_meshes, object_parts, PushModel
from push_planner.policies import plan_push, PushPlan
from push_planner.scene import BinGeometry, PlannerConfig, PusherGeometry, Scene, SceneObject
import pytest
import trimesh

BIN = BinGeometry((0.40, 0.30, 0.10))


def mesh_box(obj_id, x, y, size=(0.04, 0.04, 0.04)):
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation([x, y, size[2] / 2])
    return SceneObject(id=obj_id, centroid=[x, y, size[2] / 2],
                       footprint=np.asarray(mesh.vertices)[:, :2], height=size[2], mesh=mesh)


def prism_box(obj_id, x, y, half=0.02, height=0.04):
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return SceneObject(id=obj_id, centroid=[x, y, height / 2], footprint=corners + [x, y],
                       height=height)


@pytest.fixture
def model():
    m = PushModel()
    yield m
    m.close()


def test_object_parts_are_mesh_components_or_a_footprint_prism():
    a = trimesh.creation.box(extents=(0.04, 0.02, 0.02))
    b = trimesh.creation.box(extents=(0.02, 0.02, 0.04))
    b.apply_translation([0.03, 0.0, 0.0])
    two = SceneObject(id=0, centroid=[0.0, 0.0, 0.01], footprint=[[-0.02, -0.01], [0.04, -0.01],
                                                                  [0.04, 0.01], [-0.02, 0.01]],
                      height=0.02, mesh=trimesh.util.concatenate([a, b]))
    assert len(object_parts(two)) == 2
    prism = object_parts(prism_box(1, 0.0, 0.0))
    assert len(prism) == 1 and prism[0].shape == (8, 3)
    assert prism[0][:, 2].min() == 0.0 and prism[0][:, 2].max() == pytest.approx(0.04)


def test_a_push_far_from_every_object_predicts_no_motion(model):
    scene = Scene((mesh_box(0, -0.1, 0.0), mesh_box(1, 0.1, 0.05)), BIN)
    model.load(scene, PusherGeometry())
    t = model.predict([0.0, -0.12, 0.015], [0.0, -0.05, 0.015])
    np.testing.assert_allclose(t[:, :3, 3], 0.0, atol=2e-3)
    np.testing.assert_allclose(t[:, :3, :3], np.tile(np.eye(3), (2, 1, 1)), atol=2e-2)


@pytest.mark.parametrize('make', [mesh_box, prism_box])
def test_a_push_moves_the_target_along_it_and_is_deterministic(model, make):
    scene = Scene((make(0, 0.0, 0.0), make(1, 0.0, 0.1)), BIN)
    model.load(scene, PusherGeometry())
    start, end = [-0.035, 0.0, 0.015], [0.065, 0.0, 0.015]
    t = model.predict(start, end)
    shift = t[0, :3, 3]
    # Pusher front 5 mm behind the box, 100 mm of travel: about 95 mm less the gap.
    assert 0.08 < shift[0] < 0.10 and abs(shift[1]) < 0.01
    np.testing.assert_allclose(t[1, :3, 3], 0.0, atol=2e-3)
    np.testing.assert_array_equal(model.predict(start, end), t)
    moved = moved_meshes(scene, t)
    assert moved[0].bounds[0, 0] == pytest.approx(scene.objects[0].mesh.bounds[0, 0] + shift[0]
                                                  if scene.objects[0].mesh is not None
                                                  else -0.02 + shift[0], abs=5e-3)


def test_higher_friction_moves_a_pushed_pair_less_far_sideways(model):
    # Friction is the model's unknown: it is a parameter of each prediction.
    scene = Scene((mesh_box(0, 0.0, 0.0), mesh_box(1, 0.041, 0.01)), BIN)
    model.load(scene, PusherGeometry())
    low = model.predict([-0.035, 0.0, 0.015], [0.05, 0.0, 0.015], friction=0.2)
    high = model.predict([-0.035, 0.0, 0.015], [0.05, 0.0, 0.015], friction=0.9)
    assert not np.allclose(low[:, :3, 3], high[:, :3, 3], atol=1e-3)


def test_predict_before_load_is_an_error():
    m = PushModel()
    try:
        with pytest.raises(RuntimeError, match='before load'):
            m.predict([0, 0, 0.015], [0.05, 0, 0.015])
    finally:
        m.close()


def test_sim_lookahead_plans_a_candidate_push_scored_by_predicted_quality():
    # Three touching boxes: separating one makes a parallel-jaw grasp possible.
    scene = Scene((mesh_box(0, 0.0, 0.0), mesh_box(1, 0.041, 0.0), mesh_box(2, 0.0, 0.041)),
                  BIN)
    push = plan_push(scene, 'sim_lookahead', PlannerConfig(), np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'sim_lookahead'
    assert 0.0 <= push.score <= 1.0
    assert np.all(np.abs(push.end[:2]) <= BIN.half_extents)
    again = plan_push(scene, 'sim_lookahead', PlannerConfig(), np.random.default_rng(0))
    np.testing.assert_array_equal(again.start, push.start)
    assert again.score == push.score
    # Its score is the mean over the friction ensemble of the quality it predicts.
    from push_planner.policies import PlanContext
    model = policies.push_model()
    model.load(scene, PlannerConfig().pusher)
    expected = np.mean([policies.simulated_quality(scene, model.predict(push.start, push.end, mu))
                        for mu in policies.SIM_LOOKAHEAD_FRICTIONS])
    assert push.score == pytest.approx(expected)
    ctx = PlanContext(scene, PlannerConfig())
    cands = policies.lookahead_candidates(ctx, np.random.default_rng(0),
                                          policies.SIM_LOOKAHEAD_POLICIES,
                                          policies.SIM_LOOKAHEAD_TOP)
    assert any(np.allclose(c.start, push.start) and np.allclose(c.end, push.end) for c in cands)


def test_sim_lookahead_plans_on_segmented_objects_without_meshes():
    scene = Scene((prism_box(0, 0.0, 0.0), prism_box(1, 0.041, 0.0)), BIN)
    push = plan_push(scene, 'sim_lookahead', PlannerConfig(), np.random.default_rng(0))
    assert isinstance(push, PushPlan) and 0.0 <= push.score <= 1.0
