"""Grasps executed in the simulated cell: known answers, determinism, refused input."""

from grasp_quality.suction import resists_gravity
import numpy as np
from push_core.gripper import SuctionGripper
from push_sim import heap
from push_sim.grasp_execution import execute_grasp, GraspExecParams
from push_sim.heap import HeapObject, HeapState
from push_sim.objects import ObjectSpec
from push_sim.sim_cell import SimCell, SimConfig
from push_sim.suction_seal import (ring_rays, seal_from_ring, SealParams,
                                   wrench_within_limits)
import pybullet
import pytest

DOWN_X = np.column_stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])   # jaw axis x
DOWN_Y = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])    # jaw axis y
BOX = ObjectSpec('box', 0.05, dims=(0.04, 0.03, 0.05))   # 40 x 30 x 50 mm, 24 g


# The module's SimCell (the `cell` fixture of the repository's conftest.py).
SIM_CONFIG = SimConfig(with_robot=False, noise=False)


def box_heap(x, y):
    return HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(3, BOX, np.array([x, y, 0.025, 0, 0, 0, 1.0]))])


def settled(cell, state):
    cell.restore(state)
    heap.settle(cell.client, list(cell.bodies.values()), cell.config.heap,
                cell.config.bin.time_step)


def box_top(cell):
    return float(pybullet.getAABB(cell.bodies[3], physicsClientId=cell.client)[1][2])


def test_isolated_box_is_picked_by_the_jaws_and_leaves_the_bin(cell):
    settled(cell, box_heap(0.0, 0.0))
    phases = []
    out = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3,
                        feedback=lambda p, ph: phases.append((p, ph)))
    assert out.success, out.message
    assert not out.contact_stop
    assert 0.095 < out.rise < 0.105
    assert 3 not in cell.bodies and not cell.specs
    names = [ph for _, ph in phases]
    assert names.index('approach') < names.index('close') < names.index('lift') \
        < names.index('hold')
    assert all(b[0] >= a[0] for a, b in zip(phases, phases[1:]))
    # The gripper is gone: only the bin and the table remain in the world.
    assert pybullet.getNumBodies(physicsClientId=cell.client) == 2


PLACE = (0.0, -0.22, 0.15)   # beyond the -y wall: driver_node's default place_pose


TALL = ObjectSpec('box', 0.14, dims=(0.06, 0.05, 0.14))   # taller than the 0.10 m walls


def test_a_tall_object_is_carried_over_the_wall_not_into_it(cell):
    # Grasped on top, 0.14 m up, near the -y wall the tray stands beyond: lifted 0.10 m
    # its bottom is at the wall's top, so the carry must rise by the grasp's height
    # (yumi_motion.grasp_motion.carry_floor) before it crosses the wall.
    settled(cell, HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(3, TALL, np.array([0.0, -0.09, 0.07, 0, 0, 0, 1.0]))]))
    top = box_top(cell)
    out = execute_grasp(cell, 'suction', [0.0, -0.09, top], DOWN_Y, 0.0, 3, place=PLACE)
    assert out.success, out.message
    assert out.placed_at == pytest.approx(PLACE)
    assert cell.output.contains(cell.output.objects()[3])


def test_a_picked_box_is_carried_released_and_rests_in_the_output_area(cell):
    settled(cell, box_heap(0.0, 0.0))
    phases = []
    out = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3,
                        feedback=lambda p, ph: phases.append((p, ph)), place=PLACE)
    assert out.success, out.message
    assert out.placed_at == pytest.approx(PLACE) and out.phase == 'return'
    assert 'placed at [0.0, -0.22, 0.15] m (bin frame)' in out.message
    assert 'at rest in the output area' in out.message
    names = [ph for _, ph in phases]
    order = ['approach', 'close', 'lift', 'hold', 'place', 'release', 'return']
    assert [n for i, n in enumerate(names) if i == 0 or names[i - 1] != n] == order
    assert names.count('place') > 10 and names.count('release') > 5   # simulated, stepped
    assert all(b[0] >= a[0] for a, b in zip(phases, phases[1:])) and phases[-1][0] == 1.0
    # The carry is simulated: more than the lift and hold's 1.6 s plus the settle.
    assert out.duration > 3.0
    # Out of the bin: not a body, not in the heap state, not seen.
    assert 3 not in cell.bodies and not cell.state().objects and not cell.ground_truth()
    assert pybullet.getNumBodies(physicsClientId=cell.client) == 2
    # In the output area, inside the tray, on its floor (below its 5 cm walls), at rest.
    area = cell.output
    pose = area.objects()[3]
    assert area.contains(pose) and pose[2] < 0.05
    assert np.all(np.abs(pose[:2] - area.centre) <= area.half)
    for _ in range(120):
        pybullet.stepSimulation(physicsClientId=area.client)
    np.testing.assert_allclose(area.objects()[3][:3], pose[:3], atol=5e-4)
    # A grasp that closes on nothing places nothing and names no place phase.
    settled(cell, box_heap(0.1, 0.0))
    assert cell.output is None          # a new heap: an empty output area
    phases.clear()
    out = execute_grasp(cell, 'parallel_jaw', [-0.1, 0.0, 0.025], DOWN_Y, 0.03, None,
                        feedback=lambda p, ph: phases.append((p, ph)), place=PLACE)
    assert not out.success and out.placed_at is None and 3 in cell.bodies
    assert not {'place', 'release', 'return'} & {ph for _, ph in phases}
    assert not cell.output.objects()
    # A non-finite place point, or one with no tray beside the bin, is refused before
    # anything moves.
    before = cell.state().objects[0].pose
    with pytest.raises(ValueError, match='finite place point'):
        execute_grasp(cell, 'parallel_jaw', [0.1, 0.0, 0.025], DOWN_Y, 0.03, None,
                      place=(float('nan'), 0.0, 0.1))
    with pytest.raises(ValueError, match='place point over the output tray'):
        execute_grasp(cell, 'parallel_jaw', [0.1, 0.0, 0.025], DOWN_Y, 0.03, None,
                      place=(0.0, -0.17, 0.15))
    np.testing.assert_array_equal(cell.state().objects[0].pose, before)


LONG_BOX = ObjectSpec('box', 0.10, dims=(0.10, 0.045, 0.06))   # 108 g, flat on the floor


def test_an_object_that_falls_off_during_the_carry_fails_the_grasp(cell):
    def top():
        cell.restore(HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
            HeapObject(3, LONG_BOX, np.array([0.0, 0.0, 0.03, 0, 0, 0, 1.0]))]))
        heap.settle(cell.client, list(cell.bodies.values()), cell.config.heap,
                    cell.config.bin.time_step)
        return [0.0, 0.0, box_top(cell)]
    # At the default carry speed the seal holds all the way to the output area ...
    out = execute_grasp(cell, 'suction', top(), DOWN_X, 0.0, 3, place=PLACE)
    assert out.success and out.placed_at is not None, out.message
    # ... carried eight times faster, it breaks over the bin: the grasp fails as the real
    # path says a failed place, and the object falls back onto the bin's floor.
    out = execute_grasp(cell, 'suction', top(), DOWN_X, 0.0, 3, place=PLACE,
                        params=GraspExecParams(carry_speed=2.0))
    assert not out.success and out.failure == 'dropped' and out.phase == 'place'
    assert out.message.startswith('grasp failed during the place: seal broke during place')
    assert out.placed_at is None and out.dropped_to == 'bin', out.message
    assert 'the object fell into the bin' in out.message
    assert 3 in cell.bodies and not cell.output.objects()
    pose = cell.state().objects[0].pose
    assert heap.in_bin(pose, cell.config.bin.size) and pose[2] < 0.05


def test_a_cancel_during_the_carry_lets_go_over_the_bin(cell):
    settled(cell, box_heap(0.0, 0.0))
    phases = []
    out = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3,
                        feedback=lambda p, ph: phases.append(ph),
                        should_cancel=lambda: phases[-1] == 'place', place=PLACE)
    assert not out.success and out.canceled and out.failure == 'canceled'
    assert out.phase == 'place' and out.dropped_to == 'bin', out.message
    assert [o.id for o in cell.state().objects] == [3]
    assert cell.state().objects[0].pose[2] < 0.03     # back on the bin floor


def test_isolated_box_is_picked_by_suction_on_its_top(cell):
    settled(cell, box_heap(0.0, 0.0))
    out = execute_grasp(cell, 'suction', [0.0, 0.0, box_top(cell)], DOWN_X, 0.0, 3)
    assert out.success, out.message
    assert out.sealed and out.contact_stop
    assert 0.095 < out.rise < 0.105
    assert 3 not in cell.bodies


def test_box_in_a_corner_is_not_picked_when_a_finger_hits_the_wall(cell):
    # Pressed into the +x, +y corner; the jaw axis along x puts the +x finger (at the
    # full 50 mm opening) inside the +x wall, so it lands on the rim and never closes
    # around the box.
    x, y = 0.2 - 0.02 - 0.001, 0.15 - 0.015 - 0.001
    settled(cell, box_heap(x, y))
    before = cell.state().objects[0].pose
    out = execute_grasp(cell, 'parallel_jaw', [x, y, 0.025], DOWN_X, 0.04, 3, settle=True)
    assert not out.success
    assert out.contact_stop and out.phase == 'close'
    assert 'without holding' in out.message
    assert 3 in cell.bodies
    np.testing.assert_allclose(cell.state().objects[0].pose[:3], before[:3], atol=0.005)
    # The same grasp on the same box in the open is a pick (the failure is the wall's).
    settled(cell, box_heap(0.0, 0.0))
    assert execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_X, 0.04, 3).success


def sphere_heap(cell, radius):
    """The bin with one sphere (not a heap kind: added to the world directly)."""
    cell.restore(HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1)))
    shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=radius,
                                          physicsClientId=cell.client)
    body = pybullet.createMultiBody(0.05, shape, basePosition=[0.0, 0.0, radius],
                                    physicsClientId=cell.client)
    pybullet.changeDynamics(body, -1, lateralFriction=0.6, rollingFriction=0.01,
                            spinningFriction=0.01, physicsClientId=cell.client)
    cell.bodies[0], cell.specs[0] = body, None
    heap.settle(cell.client, [body], cell.config.heap, cell.config.bin.time_step)
    return np.array(pybullet.getBasePositionAndOrientation(body,
                                                           physicsClientId=cell.client)[0])


def test_suction_on_a_sphere_edge_fails_the_seal_and_on_its_top_seals(cell):
    centre = sphere_heap(cell, 0.04)
    # 50 deg down the side, approached top-down as the picker does: the ring spans
    # about 18 mm of height on the steep surface.
    tilt = np.deg2rad(50.0)
    edge = centre + 0.04 * np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    out = execute_grasp(cell, 'suction', edge, DOWN_X, 0.0, 0, settle=False)
    assert not out.success and not out.sealed
    assert out.message.startswith('no seal:')
    assert out.phase == 'seal'
    # Along the normal on a small sphere (12 mm radius): the cup cannot conform either.
    centre = sphere_heap(cell, 0.012)
    normal = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    rot = _frame_from_approach(-normal)
    out = execute_grasp(cell, 'suction', centre + 0.012 * normal, rot, 0.0, 0, settle=False)
    assert not out.success and 'strained' in out.message
    # The top of the large sphere is nearly flat under a 15 mm cup: sealed and lifted.
    centre = sphere_heap(cell, 0.04)
    out = execute_grasp(cell, 'suction', centre + [0.0, 0.0, 0.04], DOWN_X, 0.0, 0,
                        settle=False)
    assert out.success, out.message


def _frame_from_approach(z):
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def test_heavy_object_off_centre_breaks_the_seal(cell):
    # A 0.5 kg plate held 45 mm from its centre of mass: the moment m g d = 0.22 N m
    # is far above the cup's bending limit V r = 0.093 N m.
    plate = ObjectSpec('plate', 0.12, dims=(0.12, 0.10, 0.01))
    cell.restore(HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(0, plate, np.array([0.0, 0.0, 0.005, 0, 0, 0, 1.0]))]))
    body = cell.bodies[0]
    pybullet.changeDynamics(body, -1, mass=0.5, physicsClientId=cell.client)
    heap.settle(cell.client, [body], cell.config.heap, cell.config.bin.time_step)
    top = float(pybullet.getAABB(body, physicsClientId=cell.client)[1][2])
    out = execute_grasp(cell, 'suction', [0.045, 0.0, top], DOWN_X, 0.0, 0, settle=False)
    assert out.sealed and not out.success
    assert 'seal broke during lift' in out.message
    assert out.rise < 0.02


def test_same_seed_same_outcome():
    results = []
    for _ in range(2):
        with SimCell(SimConfig(with_robot=False, noise=False)) as c:
            c.load_heap(11, 8)
            obj = sorted(c.bodies)[0]
            pos = np.array(pybullet.getBasePositionAndOrientation(
                c.bodies[obj], physicsClientId=c.client)[0])
            jaw = execute_grasp(c, 'parallel_jaw', pos, DOWN_Y, 0.03, obj)
            top = pos + [0.0, 0.0, 0.03]
            cup = execute_grasp(c, 'suction', top, DOWN_X, 0.0, sorted(c.bodies)[-1])
            results.append(((jaw.success, jaw.message, jaw.rise),
                            (cup.success, cup.message, cup.rise),
                            np.array([o.pose for o in c.state().objects])))
    assert results[0][0] == results[1][0]
    assert results[0][1] == results[1][1]
    np.testing.assert_array_equal(results[0][2], results[1][2])


@pytest.mark.parametrize('kind, position, orientation, width, object_id, match', [
    ('parallel_jaw', [np.nan, 0.0, 0.02], DOWN_X, 0.03, 3, 'finite'),
    ('parallel_jaw', [0.0, 0.0, 0.02], [0.0, 0.0, 0.0, 0.0], 0.03, 3, 'zero'),
    ('parallel_jaw', [0.0, 0.0, 0.02], [np.nan, 0.0, 0.0, 1.0], 0.03, 3, 'finite'),
    ('parallel_jaw', [0.0, 0.0, 0.02], 2.0 * DOWN_X, 0.03, 3, 'rotation matrix'),
    ('parallel_jaw', [0.0, 0.0, 0.02], DOWN_X, 0.06, 3, 'jaw width'),
    ('parallel_jaw', [0.0, 0.0, 0.02], DOWN_X, -0.01, 3, 'jaw width'),
    ('magnet', [0.0, 0.0, 0.02], DOWN_X, 0.03, 3, 'grasp kind'),
    ('suction', [0.0, 0.0, 0.05], DOWN_X, 0.0, 7, 'object id of the heap'),
])
def test_bad_grasps_are_refused_before_anything_moves(cell, kind, position, orientation,
                                                      width, object_id, match):
    settled(cell, box_heap(0.0, 0.0))
    before = cell.state().objects[0].pose
    with pytest.raises(ValueError, match=match):
        execute_grasp(cell, kind, position, orientation, width, object_id)
    np.testing.assert_array_equal(cell.state().objects[0].pose, before)
    assert pybullet.getNumBodies(physicsClientId=cell.client) == 3


def test_seal_params_and_exec_params_validate():
    with pytest.raises(ValueError, match='flatness'):
        SealParams(flatness=0.0)
    with pytest.raises(ValueError, match='lift_height'):
        GraspExecParams(lift_height=-0.1)


def test_wrench_limits_agree_with_the_quality_models_gravity_test():
    gripper = SuctionGripper()
    rng = np.random.default_rng(0)
    for _ in range(200):
        approach = rng.normal(size=3)
        approach /= np.linalg.norm(approach)
        frame = _frame_from_approach(approach) if abs(approach[1]) < 0.99 else np.eye(3)
        com = rng.normal(scale=0.03, size=3)
        mass = rng.uniform(0.01, 1.5)
        expect = resists_gravity(np.zeros((1, 3)), frame[None], com, mass,
                                 np.array([0.5]), gripper)[0]
        weight = np.array([0.0, 0.0, -9.81 * mass])
        force, torque = -weight, -np.cross(com, weight)
        got = wrench_within_limits(frame.T @ force, frame.T @ torque, gripper, 0.5)
        assert got == expect


def test_seal_from_flat_and_broken_rings():
    gripper, params = SuctionGripper(), SealParams()
    rot = DOWN_X
    starts, ends = ring_rays([0.0, 0.0, 0.0], rot, gripper, params)
    assert starts.shape == (17, 3)
    np.testing.assert_allclose(np.linalg.norm(starts[1:, :2], axis=1), 0.0075)
    flat = starts.copy()
    flat[:, 2] = 0.0
    ok = np.ones(17, bool)
    assert seal_from_ring(flat, ok, rot, gripper, params).sealed
    bumped = flat.copy()
    bumped[5, 2] = 0.003   # one ring point 3 mm proud
    res = seal_from_ring(bumped, ok, rot, gripper, params)
    assert not res.sealed and 'not flat' in res.reason
    ok[9] = False
    res = seal_from_ring(flat, ok, rot, gripper, params)
    assert not res.sealed and res.reason.startswith('1 of 16 perimeter rays miss')


def test_grasp_without_an_object_id_picks_what_the_gripper_holds(cell):
    # Grasps planned on an observed cloud carry cluster ids, not the simulator's.
    settled(cell, box_heap(0.05, 0.0))
    out = execute_grasp(cell, 'parallel_jaw', [0.05, 0.0, 0.025], DOWN_Y, 0.03, None)
    assert out.success and out.object_id == 3, out.message
    settled(cell, box_heap(0.05, 0.0))
    out = execute_grasp(cell, 'suction', [0.05, 0.0, box_top(cell)], DOWN_X, 0.0, None)
    assert out.success and out.object_id == 3, out.message
    # Beside the box: nothing between the jaws, nothing under the cup.
    settled(cell, box_heap(0.05, 0.0))
    out = execute_grasp(cell, 'parallel_jaw', [-0.1, 0.0, 0.025], DOWN_Y, 0.03, None)
    assert not out.success and out.object_id is None and out.phase == 'close'
    out = execute_grasp(cell, 'suction', [-0.1, 0.0, 0.0], DOWN_X, 0.0, None)
    assert not out.success and out.object_id is None and out.phase == 'seal'
    assert 3 in cell.bodies


def test_execution_noise_is_seeded_and_needs_a_generator(cell):
    noisy = GraspExecParams(position_noise=0.015)
    settled(cell, box_heap(0.0, 0.0))
    with pytest.raises(ValueError, match='expected an rng'):
        execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3, noisy)
    outcomes = []
    for seed in (1, 1, 2, 3, 4, 5):
        settled(cell, box_heap(0.0, 0.0))
        out = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3,
                            noisy, settle=False, rng=np.random.default_rng(seed))
        outcomes.append((out.success, out.message, out.rise))
    assert outcomes[0] == outcomes[1]
    # 15 mm of error on a 30 mm box in a 50 mm opening: some of five draws miss it.
    assert len({o[0] for o in outcomes}) == 2


def test_cancel_lets_go_and_leaves_the_object(cell):
    settled(cell, box_heap(0.0, 0.0))
    phases = []
    out = execute_grasp(cell, 'parallel_jaw', [0.0, 0.0, 0.025], DOWN_Y, 0.03, 3,
                        feedback=lambda p, ph: phases.append(ph),
                        should_cancel=lambda: 'lift' in phases)
    assert out.canceled and not out.success
    assert out.message == 'canceled during lift'
    assert 3 in cell.bodies
    # The box fell back and settled on the floor.
    assert cell.state().objects[0].pose[2] < 0.03
    assert pybullet.getNumBodies(physicsClientId=cell.client) == 3


def test_grasp_quality_best_grasps_through_the_grasp_message_are_picked(cell):
    # The convention end to end: grasp_quality's best grasps of an isolated box, sent
    # as Grasp messages (pose quaternion), executed here.
    from grasp_quality.conversions import grasp_msg_from_result
    from grasp_quality.evaluate import evaluate_mesh_scene
    from grasp_quality.scene import MeshObject
    settled(cell, box_heap(0.03, -0.02))
    gt = cell.ground_truth(with_touches=False)
    items = [MeshObject(o.mesh, np.eye(4), o.mass, o.com, o.id) for o in gt]
    result = evaluate_mesh_scene(items, (0.4, 0.3, 0.1), rng=np.random.default_rng(0))
    kinds = set()
    for grasp in result.best_grasps:
        msg = grasp_msg_from_result(grasp)
        settled(cell, box_heap(0.03, -0.02))
        p, q = msg.pose.position, msg.pose.orientation
        out = execute_grasp(cell, msg.kind, [p.x, p.y, p.z], [q.x, q.y, q.z, q.w],
                            msg.width, msg.object_id)
        assert grasp.quality > 0.8
        assert out.success, (msg.kind, out.message)
        kinds.add(msg.kind)
    assert kinds == {'parallel_jaw', 'suction'}
