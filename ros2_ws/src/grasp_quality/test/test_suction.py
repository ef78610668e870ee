from grasp_quality import suction as su
from grasp_quality import synthetic
from grasp_quality.grippers import Uncertainty
from grasp_quality.scene import body_from_mesh_object, body_from_observed, MeshObject
import numpy as np
from push_core.gripper import SuctionGripper
import pytest
import trimesh

CUP = SuctionGripper()
DOWN = np.array([[[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]]).transpose(0, 2, 1)


def _bodies(mesh, pose=np.eye(4), mass=0.1):
    """The same object as a mesh body and as its observed top surface."""
    obj = (mesh, pose, mass)
    observed, _ = synthetic.observe_mesh_scene([obj])
    return [body_from_mesh_object(MeshObject(*obj), 0), body_from_observed(observed[0])]


def _ridge(half_width=0.02, height=0.02):
    pts = [(x, y, 0.0) for x in (-half_width, half_width) for y in (-0.03, 0.03)]
    pts += [(0.0, y, height) for y in (-0.03, 0.03)]
    return trimesh.convex.convex_hull(np.array(pts))


def _at(points):
    return np.asarray(points, float), np.repeat(DOWN, len(points), axis=0)


@pytest.mark.parametrize('which', [0, 1], ids=['mesh', 'observed'])
def test_flat_top_seals_and_edges_and_small_spheres_do_not(which):
    box = trimesh.creation.box((0.08, 0.08, 0.04))
    flat = _bodies(box, trimesh.transformations.translation_matrix((0, 0, 0.02)))[which]
    points, frames = _at([[0, 0, 0.04], [0.02, -0.02, 0.04], [0.0395, 0, 0.04]])
    centre, ring, ok = su.project_cup(flat, points, frames, CUP)
    strain = su.seal_strain(centre, ring, frames[:, :, 2], CUP)
    assert ok[:2].all() and np.all(strain[:2] < 1e-9)
    # At the box edge half the ring falls off the top: a hole or a long cone spring.
    assert not (ok[2] and strain[2] <= CUP.max_strain)
    ridge = _bodies(_ridge())[which]
    pts, frames = _at([[0.0, 0.0, 0.02]])
    assert su.suction_success(ridge, pts, frames, ridge.center_of_mass,
                              np.array([0.5]), CUP).tolist() == [False]
    assert su.seal_strain(*su.project_cup(ridge, pts, frames, CUP)[:2], frames[:, :, 2],
                          CUP)[0] > 3 * CUP.max_strain


def test_tiny_sphere_leaves_a_hole():
    sphere = trimesh.creation.icosphere(3, 0.004)
    mesh_body = _bodies(sphere, trimesh.transformations.translation_matrix((0, 0, 0.004)),
                        0.001)[0]
    pts, frames = _at([[0.0, 0.0, 0.008]])
    assert su.project_cup(mesh_body, pts, frames, CUP)[2].tolist() == [False]


def test_wrench_resistance_by_hand():
    contacts, frames = _at([[0.0, 0, 0.03]] * 4)
    com = np.array([[0, 0, 0.015], [0.0, 0, 0.015], [0.01, 0, 0.015], [0.05, 0, 0.015]])
    v = CUP.vacuum_force
    # Centred: holds while m g <= V; off-centre: the moment m g d against pi r kappa/sqrt2.
    masses = [0.9 * v / 9.81, 1.1 * v / 9.81]
    got = [su.resists_gravity(contacts[:1], frames[:1], com[:1], m, 0.5, CUP)[0]
           for m in masses]
    assert got == [True, False]
    limit = np.pi * CUP.cup_radius * CUP.elastic_limit / np.sqrt(2)
    mass = 0.2
    held = su.resists_gravity(contacts[2:], frames[2:], com[2:], mass, 0.5, CUP)
    assert held.tolist() == [mass * 9.81 * 0.01 <= limit, mass * 9.81 * 0.05 <= limit]
    assert held.tolist() == [True, False]


@pytest.mark.parametrize('which', [0, 1], ids=['mesh', 'observed'])
def test_heavy_object_off_centre_of_mass_is_worse(which):
    bar = trimesh.creation.box((0.2, 0.05, 0.03))
    body = _bodies(bar, trimesh.transformations.translation_matrix((0, 0, 0.015)),
                   0.5)[which]
    grasps = su.SuctionGrasps(*_at([[0.0, 0, 0.03], [0.05, 0, 0.03]]))
    q = su.robust_suction_quality(body, grasps, CUP, 0.5, Uncertainty(), 200,
                                  np.random.default_rng(1))
    assert q[0] > 0.85 and q[1] < 0.05


def test_sampled_suction_grasps_face_up():
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    for body in _bodies(box, trimesh.transformations.translation_matrix((0, 0, 0.025))):
        grasps = su.sample_suction_grasps(body, CUP, 50, np.random.default_rng(0))
        assert len(grasps) == 50
        np.testing.assert_allclose(grasps.points[:, 2], 0.05, atol=1e-9)
        assert np.all(grasps.frames[:, 2, 2] < -np.cos(CUP.max_approach_angle))
