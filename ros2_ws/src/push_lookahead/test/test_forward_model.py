"""The push forward model (push_lookahead.forward_model)."""

import numpy as np
from push_lookahead.forward_model import (moved_meshes, object_parts, prism_hulls,
                                          PushForwardModel)
from push_planner.scene import BinGeometry, PusherGeometry, Scene, SceneObject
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
    m = PushForwardModel()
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


def test_prism_hulls_made_once_move_to_the_same_bits_as_made_afresh():
    scene = Scene((prism_box(0, 0.0, 0.0), mesh_box(1, 0.1, 0.0), prism_box(2, -0.1, 0.05)),
                  BIN)
    hulls = prism_hulls(scene)
    assert hulls[1] is None and len(hulls[0].vertices) == 8
    rng = np.random.default_rng(3)
    for _ in range(5):
        t = np.tile(np.eye(4), (3, 1, 1))
        a = rng.uniform(-np.pi, np.pi)
        t[:, :2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        t[:, :3, 3] = rng.normal(scale=0.05, size=(3, 3))
        for fresh, cached in zip(moved_meshes(scene, t), moved_meshes(scene, t, hulls)):
            np.testing.assert_array_equal(fresh.vertices, cached.vertices)
            np.testing.assert_array_equal(fresh.faces, cached.faces)
            np.testing.assert_array_equal(fresh.face_normals, cached.face_normals)
            assert fresh.volume == cached.volume
    # moving copies leaves the cached hull where it was
    assert np.abs(hulls[0].vertices[:, :2]).max() == pytest.approx(0.02, abs=1e-6)


def test_higher_friction_makes_a_pushed_pair_slide_on_less_far(model):
    # Friction is the model's unknown: it is a parameter of each prediction. The pusher
    # front starts 5 mm behind box 0 and advances 85 mm, so it drives box 0 (and box 0
    # drives box 1) 80 mm; with little friction both slide on after the pusher stops.
    scene = Scene((mesh_box(0, 0.0, 0.0), mesh_box(1, 0.041, 0.01)), BIN)
    model.load(scene, PusherGeometry())
    start, end = [-0.035, 0.0, 0.015], [0.05, 0.0, 0.015]
    shifts = {mu: model.predict(start, end, friction=mu)[:, 0, 3] for mu in (0.2, 0.45, 0.9)}
    assert shifts[0.9][0] == pytest.approx(0.080, abs=2e-3)       # no sliding on
    assert shifts[0.2][0] > 0.080 + 8e-3                            # slides on, 8+ mm
    assert np.all(shifts[0.2] > shifts[0.45]) and np.all(shifts[0.45] > shifts[0.9])
    assert np.all(shifts[0.2] - shifts[0.9] > 0.01)                # both boxes, 10+ mm


def test_predict_before_load_is_an_error():
    m = PushForwardModel()
    try:
        with pytest.raises(RuntimeError, match='before load'):
            m.predict([0, 0, 0.015], [0.05, 0, 0.015])
    finally:
        m.close()


def test_a_prediction_does_not_depend_on_the_ones_before_it_nor_on_the_client(model):
    """Three balls touching in an L roll (chaotic: tiny differences grow): each push
    predicts the same whether it comes first or after others, in this model or another
    one. (A world restored with pybullet's restoreState instead of rebuilt kept the
    previous pushes' contacts: transform entries up to 0.48 apart.)"""
    def ball(obj_id, x, y, r=0.024):
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=r)
        mesh.apply_translation([x, y, r])
        return SceneObject(id=obj_id, centroid=[x, y, r], footprint=mesh.vertices[:, :2],
                           height=2 * r, mesh=mesh)
    scene = Scene((ball(0, 0.0, 0.0), ball(1, 0.0485, 0.0), ball(2, 0.0, 0.0485)), BIN)
    pushes = [([-0.04, 0.0, 0.015], [0.06, 0.0, 0.015], 0.45),
              ([0.0, -0.04, 0.015], [0.0, 0.06, 0.015], 0.6),
              ([0.09, 0.0, 0.015], [-0.01, 0.0, 0.015], 0.75)]
    model.load(scene, PusherGeometry())
    in_order = [model.predict(*push) for push in pushes]
    backwards = [model.predict(*push) for push in pushes[::-1]][::-1]
    other = PushForwardModel()
    try:
        other.load(scene, PusherGeometry())
        alone = [other.predict(*pushes[2])]
    finally:
        other.close()
    for a, b in zip(in_order, backwards):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(alone[0], in_order[2])
    assert np.abs(in_order[0][:, :3, 3]).max() > 0.01     # the balls did move
