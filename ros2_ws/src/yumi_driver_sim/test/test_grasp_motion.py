"""The real YuMi's grasp planned without a graph: pre-grasp, approach, lift; refusals."""

import math

import numpy as np
from push_core.frames import invert_transform, transform_points
import pytest
from scipy.spatial.transform import Rotation

from yumi_driver_sim.driver_params import default_controller_joints, RealParams
from yumi_driver_sim.real_executor import RealExecutor
from yumi_driver_sim.smart_gripper import (gripper_steps, GripperUnavailable, jaw_verdict,
                                           release_steps, RwsSmartGripper)
from yumi_driver_sim.tracking import JointStateBuffer
from yumi_motion.cell_layout import CellLayout
from yumi_motion.grasp_motion import (carry_floor, check_place_pose, DEFAULT_PLACE_POSE,
                                      GraspRefused, LIFT_HEIGHT, PLACE_CLEARANCE, plan_grasp)
from yumi_motion.push_motion import PushRefused
from yumi_motion.yumi import CHAIN_ORDER, joint_name, YumiKinematics

DOWN_Y = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])    # jaw axis bin y
LAYOUT = CellLayout()


def fk_bin(kin, arm, qs):
    bin_T_world = invert_transform(kin.world_T_bin)
    out = [kin.fk(arm, q) for q in qs]
    pos = transform_points(bin_T_world, np.array([p for p, _ in out]))
    rot = [bin_T_world[:3, :3] @ r for _, r in out]
    return pos, rot


def test_jaw_grasp_path_pre_grasp_approach_lift(kin):
    position = np.array([0.05, 0.03, 0.04])
    plan = plan_grasp(kin, LAYOUT, 'parallel_jaw', position, DOWN_Y, 0.03)
    assert plan.kind == 'parallel_jaw' and plan.width == pytest.approx(0.03)
    # The fingertip goes half a finger (20 mm) past the jaw centre along the approach.
    np.testing.assert_allclose(plan.tcp_grasp, position + [0, 0, -0.02], atol=1e-9)
    pos, rot = fk_bin(kin, plan.arm, plan.approach_q)
    # The approach ends at the grasp; its Cartesian part is the vertical line from the
    # pre-grasp at approach_height, within 2 mm; the joint move before stays above.
    np.testing.assert_allclose(pos[-1], plan.tcp_grasp, atol=0.002)
    line = pos[plan.line_start:]
    assert len(line) >= 10
    assert pos[1:plan.line_start, 2].min() >= LAYOUT.min_transit_height - 1e-3
    np.testing.assert_allclose(line[:, :2], np.repeat(plan.tcp_grasp[None, :2], len(line), 0),
                               atol=0.002)
    assert line[0, 2] == pytest.approx(LAYOUT.approach_height, abs=0.002)
    assert np.all(np.diff(line[:, 2]) < 0)
    # The fingers open along the jaw axis (the tool x axis is +-bin y) pointing down.
    for r in rot[plan.line_start:]:
        assert abs(r[:, 0] @ [0, 1, 0]) > math.cos(math.radians(2))
        assert r[:, 2] @ [0, 0, -1] > math.cos(math.radians(2))
    # The lift: 0.10 m straight up from the grasp, at most approach_speed.
    lpos, _ = fk_bin(kin, plan.arm, plan.lift_q)
    np.testing.assert_allclose(lpos[0], plan.tcp_grasp, atol=0.002)
    np.testing.assert_allclose(lpos[-1], plan.tcp_grasp + [0, 0, LIFT_HEIGHT], atol=0.002)
    np.testing.assert_allclose(lpos[:, :2], np.repeat(lpos[:1, :2], len(lpos), 0), atol=0.002)
    speed = np.linalg.norm(np.diff(lpos, axis=0), axis=1) / np.diff(plan.lift_t)
    assert speed.max() <= LAYOUT.approach_speed * 1.05
    for t in (plan.approach_t, plan.lift_t):
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert kin.within_limits(plan.approach_q) and kin.within_limits(plan.lift_q)


def test_low_jaw_grasp_stops_at_min_height_and_suction_uses_the_contact(kin):
    low = plan_grasp(kin, LAYOUT, 'parallel_jaw', [0.0, -0.04, 0.012], DOWN_Y, 0.02)
    np.testing.assert_allclose(low.tcp_grasp, [0.0, -0.04, LAYOUT.min_push_height],
                               atol=1e-9)
    cup = plan_grasp(kin, LAYOUT, 'suction', [-0.05, 0.02, 0.03], DOWN_Y, 0.0)
    np.testing.assert_allclose(cup.tcp_grasp, [-0.05, 0.02, 0.03], atol=1e-9)
    assert cup.width == 0.0


def tilted(deg):
    return Rotation.from_euler('y', deg, degrees=True).as_matrix() @ DOWN_Y


@pytest.mark.parametrize('kind, position, rotation, width, match', [
    ('parallel_jaw', [0.0, 0.0, 0.03], tilted(25.0), 0.03, 'approach 25.0 deg from vertical'),
    ('parallel_jaw', [0.0, 0.0, 0.002], DOWN_Y, 0.03, 'below min_push_height'),
    ('parallel_jaw', [0.195, 0.0, 0.03], DOWN_Y, 0.03, 'outside the workspace'),
    ('parallel_jaw', [0.0, 0.0, 0.03], DOWN_Y, 0.08, 'jaw width in'),
    ('magnet', [0.0, 0.0, 0.03], DOWN_Y, 0.03, 'grasp kind'),
    ('suction', [float('nan'), 0.0, 0.03], DOWN_Y, 0.0, 'finite'),
])
def test_refused_grasps_name_the_problem(kin, kind, position, rotation, width, match):
    with pytest.raises(GraspRefused, match=match):
        plan_grasp(kin, LAYOUT, kind, position, rotation, width)


@pytest.mark.parametrize('kind, position, deg', [('parallel_jaw', [0.0, 0.0, 0.04], 8.0),
                                                 ('suction', [0.08, -0.05, 0.03], 20.0),
                                                 ('suction', [-0.1, 0.06, 0.03], -20.0)])
def test_a_tilted_grasp_tilts_the_tool_along_its_approach(kin, kind, position, deg):
    rotation = tilted(deg)
    plan = plan_grasp(kin, LAYOUT, kind, position, rotation, 0.03 if kind != 'suction' else 0,
                      place_pose=DEFAULT_PLACE_POSE)
    pos, rot = fk_bin(kin, plan.arm, np.concatenate([plan.approach_q[plan.line_start:],
                                                     plan.lift_q]))
    np.testing.assert_allclose(pos[len(plan.approach_q) - plan.line_start - 1],
                               plan.tcp_grasp, atol=0.002)
    # Down the approach line and up the lift, the tool axis is the grasp's approach.
    approach = rotation[:, 2]
    assert min(r[:, 2] @ approach for r in rot) > math.cos(math.radians(2.0))
    if kind == 'parallel_jaw':
        assert min(abs(r[:, 0] @ rotation[:, 0]) for r in rot) > math.cos(math.radians(3.0))
    # The carry and the place: the tool upright again at the place.
    _, place_rot = fk_bin(kin, plan.arm, plan.place_q[-1:])
    assert place_rot[0][:, 2] @ [0, 0, -1] > math.cos(math.radians(2.0))
    assert kin.within_limits(plan.place_q) and kin.within_limits(plan.return_q)


@pytest.mark.parametrize('position', [[0.05, 0.03, 0.04], [-0.15, 0.1, 0.01],
                                      [0.15, -0.1, 0.03]])
def test_place_path_carries_to_the_place_pose_and_returns_home(kin, position):
    plan = plan_grasp(kin, LAYOUT, 'parallel_jaw', position, DOWN_Y, 0.03,
                      place_pose=DEFAULT_PLACE_POSE)
    place = np.array(DEFAULT_PLACE_POSE[:3])
    np.testing.assert_allclose(plan.place_point, place)
    # The place path starts where the lift ends and ends at the place point, pointing
    # down; the return starts there and ends home.
    np.testing.assert_allclose(plan.place_q[0], plan.lift_q[-1])
    np.testing.assert_allclose(plan.return_q[0], plan.place_q[-1])
    np.testing.assert_allclose(plan.return_q[-1], kin.home(plan.arm), atol=1e-9)
    ppos, prot = fk_bin(kin, plan.arm, plan.place_q)
    np.testing.assert_allclose(ppos[-1], place, atol=0.002)
    assert prot[-1][:, 2] @ [0, 0, -1] > math.cos(math.radians(2))
    # Up from the lift's end, across above the walls (min_transit_height), then the last
    # PLACE_CLEARANCE straight down to the place point, outside the bin.
    assert ppos[:, 2].min() >= min(plan.lift_tcp[-1, 2], LAYOUT.min_transit_height) - 2e-3
    above = np.flatnonzero(ppos[:, 2] >= place[2] + PLACE_CLEARANCE - 2e-3)[-1]
    descent = ppos[above:]
    assert len(descent) >= 3
    np.testing.assert_allclose(descent[:, :2], np.repeat(place[None, :2], len(descent), 0),
                               atol=0.002)
    rpos, _ = fk_bin(kin, plan.arm, plan.return_q)
    assert rpos[:, 2].min() >= place[2] - 2e-3
    for t in (plan.place_t, plan.return_t):
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert kin.within_limits(plan.place_q) and kin.within_limits(plan.return_q)
    # Without a place pose the plan ends with the lift, as before.
    assert plan_grasp(kin, LAYOUT, 'parallel_jaw', position, DOWN_Y, 0.03).place_q is None


@pytest.mark.parametrize('kind, position', [('suction', [0.0, -0.09, 0.14]),
                                            ('parallel_jaw', [0.1, 0.05, 0.13])])
def test_a_tall_object_is_carried_above_the_walls_not_through_them(kin, kind, position):
    # Grasped 0.11-0.14 m above the floor, the object hangs that far below the fingertip:
    # the carry keeps the fingertip min_transit_height above that, until the descent.
    plan = plan_grasp(kin, LAYOUT, kind, position, DOWN_Y, 0.03 if kind != 'suction' else 0.0,
                      place_pose=DEFAULT_PLACE_POSE)
    hang = plan.tcp_grasp[2]
    floor = carry_floor(LAYOUT, hang)
    assert floor == pytest.approx(LAYOUT.min_transit_height + hang) and floor > 0.22
    ppos, _ = fk_bin(kin, plan.arm, plan.place_q)
    place = np.array(DEFAULT_PLACE_POSE[:3])
    over = np.linalg.norm(ppos[:, :2] - place[:2], axis=1) <= 0.002
    descent = np.flatnonzero(~over)[-1] + 1          # the last stretch over the place
    rise = np.flatnonzero(ppos[:, 2] >= floor - 2e-3)[0]
    assert ppos[rise:descent + 1, 2].min() >= floor - 2e-3
    np.testing.assert_allclose(ppos[:rise + 1, :2], np.repeat(ppos[:1, :2], rise + 1, 0),
                               atol=0.002)                    # straight up first
    assert ppos[-1, 2] == pytest.approx(place[2], abs=0.002)


@pytest.mark.parametrize('pose, match', [
    ((0.0, 0.0, 0.15, 1.0, 0, 0, 0), 'inside the bin'),
    ((0.22, 0.17, 0.15, 1.0, 0, 0, 0), 'inside the bin'),
    ((0.0, -0.5, 0.15, 1.0, 0, 0, 0), "outside the layout's place limits"),
    ((0.0, -0.22, 0.01, 1.0, 0, 0, 0), "outside the layout's place limits"),
    ((0.0, -0.22, float('nan'), 1.0, 0, 0, 0), 'finite place_pose'),
    ((0.0, -0.22, 0.15, 0, 0, 0, 0), 'non-zero quaternion'),
    ((0.0, -0.22, 0.15), r'shape \(7,\)'),
    ((0.0, -0.22, 0.15, 0, 0, 0, 1.0), 'deg from straight down'),
])
def test_bad_place_poses_name_the_problem(kin, pose, match):
    with pytest.raises(GraspRefused, match=match):
        check_place_pose(pose, LAYOUT)
    with pytest.raises(GraspRefused, match=match):
        plan_grasp(kin, LAYOUT, 'parallel_jaw', [0.05, 0.03, 0.04], DOWN_Y, 0.03,
                   place_pose=pose)


def test_place_pose_no_arm_reaches_is_refused(kin):
    # Beyond the +x wall, high: within the limits, out of either arm's reach from this
    # grasp's side.
    far = CellLayout(place_max=(0.6, 0.6, 0.6))
    with pytest.raises(GraspRefused, match='cannot reach the place_pose'):
        plan_grasp(kin, far, 'parallel_jaw', [-0.12, 0.0, 0.03], DOWN_Y, 0.03,
                   place_pose=(0.55, 0.0, 0.5, 1.0, 0, 0, 0))


def states_near_home(offset_deg=5.0):
    states = JointStateBuffer()
    for arm in ('left', 'right'):
        q = YumiKinematics.home(arm) + np.radians(offset_deg)
        states.update([joint_name(arm, n) for n in CHAIN_ORDER], q, 0.0)
    return states


def test_executor_grasp_trajectories_hold_the_other_arm_and_chain(kin):
    executor = RealExecutor(kin, LAYOUT, RealParams(dry_run=False))
    states = states_near_home()
    prepared = executor.prepare_grasp('parallel_jaw', [0.05, 0.03, 0.04],
                                      Rotation.from_matrix(DOWN_Y).as_quat(), 0.03, states,
                                      now=0.1)
    approach, lift = prepared.approach, prepared.lift
    assert approach.joint_names == lift.joint_names == default_controller_joints()
    assert prepared.place is None and prepared.ret is None
    q_now = states.positions(approach.joint_names)
    np.testing.assert_allclose(approach.start, q_now)
    # The other arm is held at its joint states in both trajectories.
    held = ~approach.moving
    assert held.sum() == 7 and np.array_equal(approach.moving, lift.moving)
    np.testing.assert_allclose(approach.positions[:, held],
                               np.repeat(q_now[None, held], len(approach.times), 0))
    np.testing.assert_allclose(lift.positions[:, held],
                               np.repeat(q_now[None, held], len(lift.times), 0))
    # The lift starts where the approach ends.
    np.testing.assert_allclose(lift.start, approach.final)
    assert approach.times[0] >= RealParams().start_delay
    assert 'parallel_jaw with the' in prepared.summary and 'from joint states' in prepared.summary
    # With a place pose: place and return chain on, the other arm still held.
    placed = executor.prepare_grasp('parallel_jaw', [0.05, 0.03, 0.04],
                                    Rotation.from_matrix(DOWN_Y).as_quat(), 0.03, states,
                                    now=0.1, place_pose=DEFAULT_PLACE_POSE)
    np.testing.assert_allclose(placed.place.start, placed.lift.final)
    np.testing.assert_allclose(placed.ret.start, placed.place.final)
    for traj in (placed.place, placed.ret):
        np.testing.assert_allclose(traj.positions[:, held],
                                   np.repeat(q_now[None, held], len(traj.times), 0))
    assert placed.duration() == pytest.approx(sum(
        t.duration for t in (placed.approach, placed.lift, placed.place, placed.ret)))
    assert 'place ' in placed.summary and 'return ' in placed.summary
    # Stale joint states are refused live, as for a push.
    with pytest.raises(PushRefused, match='never received|last received'):
        executor.prepare_grasp('parallel_jaw', [0.05, 0.03, 0.04], [0, 0, 0, 1.0], 0.03,
                               JointStateBuffer(), now=0.1)


def test_release_steps_reopen_the_jaws_or_turn_the_vacuum_off():
    # The jaws open as before the approach (so they are read back the same way).
    assert release_steps('parallel_jaw', 0.03) == [('MOVE_TO', 20.0)]
    assert release_steps('suction', 0.0) == [('VACUUM_OFF_1', 0.0)]
    with pytest.raises(ValueError, match='grasp kind'):
        release_steps('magnet', 0.0)


def test_jaw_step_is_verified_only_by_a_read_back():
    # Nothing to read (sg_position_symbol ''): not a failure, but said unverified.
    ok, message = jaw_verdict(20.0, None, 2.0)
    assert ok and message.startswith('gripper steps unverified')
    assert jaw_verdict(20.0, (True, 21.5, 'ok'), 2.0) == (
        True, 'jaws read back at 21.5 mm (commanded 20.0 mm)')
    ok, message = jaw_verdict(20.0, (True, 23.0, 'ok'), 2.0)   # the fingers were blocked
    assert not ok and message == ('jaws at 23.0 mm read back, commanded 20.0 mm '
                                  '(sg_position_tolerance 2.0 mm)')
    assert not jaw_verdict(20.0, (True, float('nan'), 'ok'), 2.0)[0]
    ok, message = jaw_verdict(20.0, (False, float('nan'), 'get_rapid_num: no answer'), 2.0)
    assert not ok and message == 'reading the jaws back: get_rapid_num: no answer'


def test_gripper_steps_and_missing_interface(monkeypatch):
    # MOVE_TO targets one finger's travel by default: (width + 10 mm) / 2, at most 25 mm.
    assert gripper_steps('parallel_jaw', 0.03) == ([('MOVE_TO', 20.0)], [('GRIP_IN', 0.0)])
    assert gripper_steps('parallel_jaw', 0.045) == ([('MOVE_TO', 25.0)], [('GRIP_IN', 0.0)])
    # Target as the gap: the jaws open only 25 mm, a wider grasp is refused, not clipped.
    assert gripper_steps('parallel_jaw', 0.012, target_is_gap=True)[0] == [('MOVE_TO', 22.0)]
    with pytest.raises(ValueError, match=r'jaw opening in \[0, 25\] mm .* got 30.0 mm'):
        gripper_steps('parallel_jaw', 0.03, target_is_gap=True)
    with pytest.raises(ValueError, match=r'in \[0, 50\] mm .* got 60.0 mm'):
        gripper_steps('parallel_jaw', 0.06)
    assert gripper_steps('suction', 0.0) == ([], [('VACUUM_ON_1', 0.0)])
    with pytest.raises(ValueError, match='grasp kind'):
        gripper_steps('magnet', 0.0)
    # Without abb_ros2's message packages the interface says what is missing.
    import importlib

    def missing(name, *args):
        raise ImportError(f'No module named {name!r}')
    monkeypatch.setattr(importlib, 'import_module', missing)
    with pytest.raises(GripperUnavailable, match='abb_rapid_sm_addin_msgs'):
        RwsSmartGripper(node=None)


def test_grasp_quality_samples_within_the_drivers_tilt_limit():
    """One tilt limit: what grasp quality may return is what the driver executes."""
    from push_core.gripper import (MAX_APPROACH_TILT, MAX_APPROACH_TILT_DEG,
                                   ParallelJawGripper, SuctionGripper)
    from yumi_motion.grasp_motion import MAX_TILT_DEG
    assert MAX_TILT_DEG == MAX_APPROACH_TILT_DEG == 20.0
    assert max(ParallelJawGripper().max_approach_angle,
               SuctionGripper().max_approach_angle) <= MAX_APPROACH_TILT


def test_grasp_quality_reach_rule_is_the_drivers():
    # push_core.reach.within_reach (what grasp quality applies) refuses exactly the
    # grasps whose points grasp_points refuses, both grippers, tilts within the limit.
    from push_core.gripper import MAX_APPROACH_TILT_DEG, ParallelJawGripper
    from push_core.reach import within_reach
    from yumi_motion.grasp_motion import grasp_points
    rng = np.random.default_rng(4)
    jaw = ParallelJawGripper()
    n = 400
    a = np.radians(rng.uniform(0.0, MAX_APPROACH_TILT_DEG - 0.1, n))
    b = rng.uniform(0.0, 2 * np.pi, n)
    approach = np.column_stack([np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), -np.cos(a)])
    positions = np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.15, 0.15, n),
                                 rng.uniform(0.0, 0.1, n)])
    frames = []
    for z in approach:
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        frames.append(np.column_stack([x, np.cross(z, x), z]))
    frames = np.array(frames)
    for kind in ('parallel_jaw', 'suction'):
        allowed = within_reach(kind, positions, frames, jaw.finger_length)
        driver = []
        for p, r in zip(positions, frames):
            try:
                grasp_points(kind, p, r, LAYOUT, jaw)
                driver.append(True)
            except GraspRefused:
                driver.append(False)
        assert allowed.tolist() == driver
        assert 0.2 < allowed.mean() < 0.9, allowed.mean()
