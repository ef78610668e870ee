from grasp_quality import evaluate as ev
from grasp_quality.scene import (body_from_mesh_object, body_from_observed,
                                 estimate_normals, MeshObject, ObservedObject)
import numpy as np
import pytest
import trimesh


def _grid(n=10, z=0.03, pitch=0.002):
    g = np.arange(n) * pitch
    x, y = np.meshgrid(g, g)
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def test_pca_normals_of_a_tilted_plane_point_up():
    pts = _grid(12)
    tilt = trimesh.transformations.rotation_matrix(0.4, [1, 0, 0])[:3, :3]
    normals = estimate_normals(pts @ tilt.T)
    np.testing.assert_allclose(normals, np.tile(tilt[:, 2], (len(pts), 1)), atol=1e-9)
    towards = estimate_normals(pts, viewpoint=[0, 0, -1.0])
    np.testing.assert_allclose(towards[:, 2], -1.0)


def test_observed_prism_mass_and_height_field_hole():
    body = body_from_observed(ObservedObject(_grid(16), 3), density=1000.0)
    assert body.mass == pytest.approx(1000.0 * 0.03 * 0.03 * 0.03, rel=1e-9)
    assert body.mesh.is_watertight and body.mesh.volume > 0.0
    np.testing.assert_allclose(np.sort(body.mesh.face_normals[:, 2]),
                               [-1.0] * 2 + [0.0] * 8 + [1.0] * 2, atol=1e-12)
    np.testing.assert_allclose(body.center_of_mass, [0.015, 0.015, 0.015])
    down = np.array([[0, 0, -1.0], [0, 0, -1.0]])
    t, _, hit = body.surface.cast(np.array([[0.01, 0.01, 0.1], [0.05, 0.01, 0.1]]), down)
    assert hit.tolist() == [True, False] and t[0] == pytest.approx(0.07)


def test_bad_observed_input():
    with pytest.raises(ValueError, match='expected at least 10 points of object 4'):
        body_from_observed(ObservedObject(_grid(3)[:5], 4))
    pts = _grid()
    pts[3, 1] = np.nan
    with pytest.raises(ValueError, match='expected finite points of object 0'):
        body_from_observed(ObservedObject(pts, 0))
    line = np.column_stack([np.arange(20) * 0.002, np.zeros(20), np.full(20, 0.02)])
    with pytest.raises(ValueError, match='expected a footprint of positive area'):
        body_from_observed(ObservedObject(line, 0))
    with pytest.raises(ValueError, match='height > 1 mm'):
        body_from_observed(ObservedObject(_grid(z=0.0), 0))
    with pytest.raises(ValueError, match=r'expected mass of object 0 \(kg\) > 0'):
        body_from_observed(ObservedObject(_grid(), 0, mass=0.0))


def test_bad_mesh_input():
    box = trimesh.creation.box((0.03, 0.03, 0.03))
    opened = trimesh.Trimesh(box.vertices, box.faces[:-1])
    with pytest.raises(ValueError, match='expected a watertight mesh for object 0'):
        body_from_mesh_object(MeshObject(opened), 0)
    with pytest.raises(ValueError, match=r'expected mass of object 2 \(kg\) > 0'):
        body_from_mesh_object(MeshObject(box, mass=0.0, object_id=2), 0)
    with pytest.raises(ValueError, match='expected a rigid transform'):
        body_from_mesh_object(MeshObject(box, pose=np.diag([2.0, 1, 1, 1])), 0)
    with pytest.raises(ValueError, match=r'expected bin_size \[L, W, H\] of 3 finite positive'):
        ev.evaluate_mesh_scene([(box, np.eye(4))], bin_size=[0.4, np.nan, 0.1])
