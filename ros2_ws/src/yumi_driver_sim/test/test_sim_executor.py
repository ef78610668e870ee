"""The simulated cell behind driver_node mode sim, without a graph."""

import json

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_sim.camera import CameraParams
from push_sim.sim_cell import SimConfig
import pytest
from yumi_driver_sim.sim_executor import SimExecutor


@pytest.fixture(scope='module')
def sim(tmp_path_factory):
    executor = SimExecutor(SimConfig(camera=CameraParams(width=96, height=72),
                                     cache_dir=str(tmp_path_factory.mktemp('cache'))))
    yield executor
    executor.close()


def test_frames_before_a_heap_and_reuse_until_the_heap_moves(sim):
    assert not sim.has_heap and sim.frame() is None
    message, state = sim.load_heap(3, 3)
    assert message == 'heap seed 3: 3 objects settled'
    assert len(json.loads(state)['objects']) == 3
    first = sim.frame()
    assert first.points.shape == (72, 96, 3) and first.rgb.shape == (72, 96, 3)
    assert sim.frame(reuse=True) is first
    # A new render has new noise.
    second = sim.frame()
    assert second is not first
    assert not np.array_equal(second.points, first.points, equal_nan=True)
    # Visible points are the object's pixels mapped into the bin frame.
    obj = second.truth[0]
    bin_T_sensor = matrix_from_pose(sim.camera.sensor_to_bin)
    np.testing.assert_allclose(second.visible[obj.id], transform_points(
        bin_T_sensor, second.points[second.ids == obj.id].astype(np.float64)))
    # Loading again clears the frame kept for reuse.
    sim.load_heap(3, 3)
    assert sim.frame(reuse=True) is not second


def test_push_refused_canceled_and_executed(sim):
    sim.load_heap(1, 2)
    before = sim.frame()
    refused = sim.execute_push((0.0, 0.0, 0.5), (0.05, 0.0, 0.5))
    assert not refused.success and 'push height' in refused.message and not refused.arm
    assert sim.frame(reuse=True) is not before  # a refused push still drops the cache
    progress = []
    canceled = sim.execute_push((-0.15, -0.05, 0.015), (0.0, -0.05, 0.015),
                                feedback=lambda p, tcp: progress.append(p),
                                should_cancel=lambda: len(progress) >= 3)
    assert canceled.canceled and not canceled.success and canceled.message == 'canceled'
    assert 3 <= len(progress) and max(progress) < 0.5


def _box_state():
    from push_sim.heap import HeapObject, HeapState
    from push_sim.objects import ObjectSpec
    box = ObjectSpec('box', 0.05, dims=(0.04, 0.03, 0.05))
    return HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
        HeapObject(3, box, np.array([0.0, 0.0, 0.025, 0, 0, 0, 1.0]))])


def test_heap_file_bare_or_under_state_and_bad_files(sim, tmp_path):
    state = _box_state()
    bare, wrapped = tmp_path / 'bare.json', tmp_path / 'wrapped.json'
    bare.write_text(state.to_json())
    wrapped.write_text(json.dumps({'source': 'test', 'state': state.to_dict()}))
    for path in (bare, wrapped):
        message, text = sim.load_heap_file(str(path))
        assert message == f'heap file {path}: 1 objects'
        loaded = json.loads(text)['objects']
        assert [o['id'] for o in loaded] == [3]
        np.testing.assert_allclose(loaded[0]['pose'], state.objects[0].pose, atol=1e-6)
    (tmp_path / 'junk.json').write_text('{"objects": 3}')
    for path, match in ((tmp_path / 'missing.json', 'readable heap JSON'),
                        (tmp_path / 'junk.json', 'expected a HeapState')):
        with pytest.raises(ValueError, match=match):
            sim.load_heap_file(str(path))


def test_grasp_picks_any_object_and_drops_the_frame_cache(sim, tmp_path):
    path = tmp_path / 'box.json'
    path.write_text(_box_state().to_json())
    sim.load_heap_file(str(path))
    before = sim.frame()
    with pytest.raises(ValueError, match='grasp kind'):
        sim.execute_grasp('magnet', (0, 0, 0.025), (0, 0, 0, 1), 0.03)
    assert sim.frame(reuse=True) is not before    # as a refused push: the cache is dropped
    before = sim.frame(reuse=True)
    down_y = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])   # jaw axis y
    phases = []
    out = sim.execute_grasp('parallel_jaw', (0.0, 0.0, 0.025), down_y, 0.03,
                            feedback=lambda p, phase: phases.append(phase))
    assert out.success and out.object_id == 3, out.message
    assert {'approach', 'close', 'lift', 'hold'} <= set(phases)
    assert json.loads(sim.state_json())['objects'] == []
    after = sim.frame(reuse=True)
    assert after is not before and not np.any(after.ids == 3)
    missed = sim.execute_grasp('parallel_jaw', (0.0, 0.0, 0.025), down_y, 0.03)
    assert not missed.success and missed.object_id is None


def test_a_placed_object_is_in_the_output_area_not_the_heap(sim):
    sim.load_heap(0, 1)
    obj = sim.frame().truth[0]
    top = sim.frame(reuse=True).visible[obj.id]
    centre = top.mean(axis=0)
    place = (0.0, -0.22, 0.15)
    out = sim.execute_grasp('suction', [centre[0], centre[1], top[:, 2].max()],
                            [1.0, 0.0, 0.0, 0.0], 0.0, place=place)
    assert out.success, out.message
    assert sim.placed == [(obj.id, place)]
    assert not json.loads(sim.state_json())['objects'] and not sim.frame().truth
    # Carried in physics: it rests in the output tray beside the bin.
    resting = sim.cell.output.objects()
    assert list(resting) == [obj.id] and sim.cell.output.contains(resting[obj.id])
    assert not np.any(sim.frame().ids == obj.id)
    # A new heap empties the output area.
    sim.load_heap(0, 1)
    assert sim.placed == [] and sim.cell.output is None


def test_plan_grasp_refuses_what_no_arm_reaches_as_the_real_driver(sim, tmp_path):
    from yumi_motion.grasp_motion import DEFAULT_PLACE_POSE, GraspRefused
    path = tmp_path / 'box.json'
    path.write_text(_box_state().to_json())
    sim.load_heap_file(str(path))
    before = sim.state_json()
    down_y = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])
    plan = sim.plan_grasp('parallel_jaw', (0.0, 0.0, 0.025), down_y, 0.03, DEFAULT_PLACE_POSE)
    assert plan.arm in ('left', 'right') and plan.place_q is not None
    # Beyond the workspace, and (found by search) one inside it the IK cannot reach
    # with the cup tilted 7.8 deg: the sim's free gripper would execute both.
    a, b = np.radians(7.8), np.radians(331.1)
    z = np.array([np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), -np.cos(a)])
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    corner = np.column_stack([x, np.cross(z, x), z])
    for position, rotation, match in (((0.195, 0.0, 0.03), down_y, 'outside the workspace'),
                                      ((-0.1431, 0.1196, 0.0817), corner, 'cannot reach')):
        with pytest.raises(GraspRefused, match=match):
            sim.plan_grasp('suction', position, rotation, 0.0, DEFAULT_PLACE_POSE)
    assert sim.state_json() == before
