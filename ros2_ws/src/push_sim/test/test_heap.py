"""Heaps: seeded, settled, serialisable and exactly restorable."""

import numpy as np
from push_sim.heap import HeapState
from push_sim.objects import ObjectSpec
from push_sim.sim_cell import SimCell, SimConfig
import pytest


def poses(state):
    return np.array([o.pose for o in state.objects])


def test_same_seed_same_settled_heap(cell):
    first = cell.load_heap(5, 8)
    with SimCell(SimConfig(with_robot=False)) as other:
        second = other.load_heap(5, 8)
    assert [o.spec for o in first.objects] == [o.spec for o in second.objects]
    np.testing.assert_allclose(poses(first)[:, :3], poses(second)[:, :3], atol=1e-3)
    assert first.friction == second.friction
    different = cell.load_heap(6, 8)
    assert [o.spec for o in different.objects] != [o.spec for o in first.objects]


def test_heap_is_settled_inside_the_bin(cell):
    state = cell.load_heap(2, 10)
    assert len(state.objects) >= 8
    for obj in state.objects:
        assert abs(obj.pose[0]) < 0.2 and abs(obj.pose[1]) < 0.15
        assert 0.0 < obj.pose[2] < 0.15
    for gt in cell.ground_truth(with_touches=False):
        # Nothing sinks through the floor by more than the contact slop.
        assert gt.mesh.vertices[:, 2].min() > -0.003


def test_json_round_trip_and_exact_restore(cell):
    state = cell.load_heap(3, 6)
    text = state.to_json()
    back = HeapState.from_json(text)
    assert back.to_json() == text
    cell.load_heap(4, 6)
    cell.restore(back)
    np.testing.assert_allclose(poses(cell.state()), poses(state), atol=1e-9)
    assert cell.state().friction == state.friction


def test_ground_truth_is_consistent(cell):
    state = cell.load_heap(1, 6)
    gt = cell.ground_truth()
    assert [g.id for g in gt] == [o.id for o in state.objects]
    for g, o in zip(gt, state.objects):
        np.testing.assert_allclose(g.com, o.pose[:3])
        assert g.height == pytest.approx(g.mesh.vertices[:, 2].max())
        assert g.mass > 0
        assert g.footprint.shape[1] == 2
        for other in g.touches:
            assert g.id in next(x.touches for x in gt if x.id == other)


def test_bad_inputs(cell):
    with pytest.raises(ValueError, match='non-negative integer seed'):
        cell.load_heap(-1, 3)
    with pytest.raises(ValueError, match='number of objects'):
        cell.load_heap(1, -2)
    with pytest.raises(ValueError, match='pose of object'):
        HeapState.from_dict({'seed': 1, 'friction': 0.5, 'bin_size': [0.4, 0.3, 0.1],
                             'objects': [{'id': 0, 'pose': [0, 0, 0],
                                          'spec': {'kind': 'box', 'size': 0.05, 'index': -1,
                                                   'dims': [0.05, 0.05, 0.05],
                                                   'shape_seed': 0}}]})


def test_rocking_object_is_damped_and_the_heap_left_static():
    import pybullet
    from push_sim import heap
    from push_sim.heap import HeapParams
    with SimCell(SimConfig(with_robot=False)) as cell:
        cell.restore(cell.load_heap(1, 0))
        spec = ObjectSpec('cylinder', 0.08, dims=(0.03, 0.08))

        def spinning_cylinder():
            # Upright and spun about its axis: spinning friction alone takes seconds.
            body = heap.spawn_object(cell.client, spec, [0, 0, 0.0402, 0, 0, 0, 1], 0.5,
                                     cell.config.objects, cell.config.cache_dir)
            pybullet.resetBaseVelocity(body, [0, 0, 0], [0, 0, 40.0],
                                       physicsClientId=cell.client)
            return body

        body = spinning_cylinder()
        for _ in range(200):
            pybullet.stepSimulation(physicsClientId=cell.client)
        params = HeapParams(max_time=0.1, damp_time=2.0)
        assert heap.moving(cell.client, [body], params) == [body]
        pybullet.removeBody(body, physicsClientId=cell.client)
        body = spinning_cylinder()
        t = heap.settle(cell.client, [body], params, cell.config.bin.time_step)
        # Free, it still spins after 0.83 s; capped at 0.1 s and damped it is static
        # well before that (about 0.56 s).
        assert 0.1 < t < 0.75
        lin, ang = pybullet.getBaseVelocity(body, physicsClientId=cell.client)
        assert np.allclose(lin, 0) and np.allclose(ang, 0)


def test_reserved_objects_cannot_be_restored():
    data = {'seed': 1, 'friction': 0.5, 'bin_size': [0.4, 0.3, 0.1],
            'objects': [{'id': 0, 'pose': [0, 0, 0.05, 0, 0, 0, 1],
                         'spec': {'kind': 'urdf', 'size': 0.05, 'index': 900, 'dims': [],
                                  'shape_seed': 0}}]}
    with pytest.raises(ValueError, match='800..999 are reserved'):
        HeapState.from_dict(data)
