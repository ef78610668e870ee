"""Object models: the 800-999 guard, sizes, generated shapes, cached URDFs."""

import os

import numpy as np
from push_sim import objects
from push_sim.objects import ObjectParams, ObjectSpec
import pybullet
import pytest


@pytest.mark.parametrize('index', [800, 850, 999])
def test_reserved_random_urdfs_are_refused(index):
    with pytest.raises(ValueError, match='800..999 are reserved'):
        objects.check_random_urdf_index(index)
    with pytest.raises(ValueError, match='800..999 are reserved'):
        objects.random_urdf_obj_path(index)
    with pytest.raises(ValueError, match='800..999 are reserved'):
        objects.object_parts(ObjectSpec('urdf', 0.05, index=index))


def test_bad_indices_and_ranges_are_refused():
    with pytest.raises(ValueError, match='expected a random_urdfs index'):
        objects.check_random_urdf_index(-1)
    with pytest.raises(ValueError, match='expected an integer'):
        objects.check_random_urdf_index(1.5)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match='800..999'):
        objects.random_spec(rng, ObjectParams(urdf_range=(700, 820)))
    with pytest.raises(ValueError, match='size_range'):
        objects.random_spec(rng, ObjectParams(size_range=(0.05, 0.2)))
    with pytest.raises(ValueError, match='object size'):
        objects.check_spec(ObjectSpec('box', 0.2, dims=(0.2, 0.1, 0.1)))
    with pytest.raises(ValueError, match='object kind'):
        objects.check_spec(ObjectSpec('sphere', 0.05))


def test_random_specs_never_draw_reserved_objects():
    rng = np.random.default_rng(3)
    params = ObjectParams(kind_weights={'urdf': 1.0})
    indices = [objects.random_spec(rng, params).index for _ in range(2000)]
    assert max(indices) <= 799
    assert min(indices) >= 0
    assert len(set(indices)) > 700


@pytest.mark.parametrize('kind', objects.KINDS)
def test_every_kind_is_scaled_and_centred(kind):
    rng = np.random.default_rng(7)
    params = ObjectParams(kind_weights={kind: 1.0}, size_range=(0.05, 0.05))
    spec = objects.random_spec(rng, params)
    mesh = objects.object_mesh(spec)
    assert spec.kind == kind
    assert np.max(mesh.extents) == pytest.approx(0.05, abs=1e-9)
    # Object frame origin at the centre of mass of the (volume) mesh.
    parts = objects.object_parts(spec)
    com = sum(p.center_mass * p.volume for p in parts) / sum(p.volume for p in parts)
    np.testing.assert_allclose(com, 0.0, atol=2e-3 if kind == 'bottle' else 1e-6)
    assert all(p.is_convex for p in parts)


def test_urdf_is_cached_and_loads_with_the_right_mass(tmp_path):
    spec = ObjectSpec('box', 0.1, dims=(0.1, 0.05, 0.02))
    params = ObjectParams(density=500.0)
    path = objects.write_object_urdf(spec, params, str(tmp_path))
    assert objects.write_object_urdf(spec, params, str(tmp_path)) == path
    assert os.path.exists(path)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(path, physicsClientId=client)
        mass = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[0]
        lo, hi = pybullet.getAABB(body, -1, physicsClientId=client)
    finally:
        pybullet.disconnect(client)
    assert mass == pytest.approx(500.0 * 0.1 * 0.05 * 0.02, rel=1e-6)
    # pybullet's AABB includes its 3 mm collision margin on each side.
    np.testing.assert_allclose(np.subtract(hi, lo), [0.106, 0.056, 0.026], atol=1e-3)


def test_an_object_whose_mesh_has_no_finite_vertices_is_refused_by_name():
    # pybullet_data's random_urdfs/168/168.obj: every vertex is nan.
    with pytest.raises(ValueError, match='random_urdfs/168: its mesh loads with 0 finite'):
        objects.object_parts(objects.ObjectSpec('urdf', 0.05, index=168))


def test_spec_round_trips_through_dict():
    spec = objects.random_spec(np.random.default_rng(11), ObjectParams())
    assert ObjectSpec.from_dict(spec.to_dict()) == spec
