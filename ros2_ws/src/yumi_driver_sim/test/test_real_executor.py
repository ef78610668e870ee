"""The real YuMi's push without a graph: trajectory of 14 joints, refusals, following."""

from dataclasses import replace

import numpy as np
from push_core.frames import invert_transform, transform_points
import pytest

from yumi_driver_sim.driver_params import default_controller_joints, RealParams
from yumi_driver_sim.real_executor import RealExecutor
from yumi_driver_sim.tracking import ARRIVED, FAULT, JointStateBuffer, RUNNING
from yumi_driver_sim.trajectory import check_trajectory_limits, trajectory_from_plan
from yumi_motion.cell_layout import CellLayout
from yumi_motion.push_motion import PushRefused
from yumi_motion.yumi import CHAIN_ORDER, joint_name, YumiKinematics

START, END = np.array([-0.06, 0.02, 0.015]), np.array([0.06, 0.02, 0.015])


def states_near_home(offset_deg=5.0, prefix='', now=0.0):
    states = JointStateBuffer()
    for arm in ('left', 'right'):
        q = YumiKinematics.home(arm) + np.radians(offset_deg)
        states.update([joint_name(arm, n, prefix) for n in CHAIN_ORDER], q, now)
    return states


def test_trajectory_names_all_14_joints_and_holds_the_other_arm(kin):
    # max_joint_velocity above every joint's limit: the plan's own timing is sent.
    executor = RealExecutor(kin, CellLayout(), RealParams(dry_run=False,
                                                          max_joint_velocity=10.0))
    states = states_near_home()
    prepared = executor.prepare(START, END, states, now=0.1)
    traj = prepared.trajectory
    assert traj.joint_names == default_controller_joints()
    assert traj.joint_names[:2] == ('robl_joint_1', 'robl_joint_2')
    assert traj.joint_names[7:9] == ('robr_joint_1', 'robr_joint_2')
    plan = prepared.plan
    moving = [joint_name(plan.arm, n) for n in range(1, 8)]
    assert [traj.joint_names[i] for i in np.flatnonzero(traj.moving)] == moving
    still = ~traj.moving
    np.testing.assert_array_equal(traj.positions[:, still],
                                  np.repeat(traj.start[None, still], len(traj.times), 0))
    np.testing.assert_allclose(traj.start, states.positions(traj.joint_names))
    # Chain order in the plan, numeric order in the controller: joint 7 of the arm.
    j7 = traj.joint_names.index(joint_name(plan.arm, 7))
    np.testing.assert_allclose(traj.positions[:, j7], plan.q[1:, 2])
    np.testing.assert_allclose(traj.times, plan.t[1:] + 0.5)
    assert 'from joint states' in prepared.summary and '14 joints' in prepared.summary
    # The FK of what is sent follows the push line within 2 mm at push height.
    bin_T_world = invert_transform(kin.world_T_bin)
    cols = [traj.joint_names.index(joint_name(plan.arm, n)) for n in CHAIN_ORDER]
    tcp = transform_points(bin_T_world, np.array([kin.fk(plan.arm, q[cols])[0]
                                                  for q in traj.positions]))
    on = np.abs(tcp[:, 2] - 0.015) < 0.003
    d = END - START
    s = np.clip((tcp[on] - START) @ d / (d @ d), 0, 1)
    assert on.sum() >= 20 and np.linalg.norm(tcp[on] - (START + s[:, None] * d),
                                             axis=1).max() < 0.002
    assert s.min() < 0.02 and s.max() > 0.98


def test_prefix_and_custom_joint_order(kin):
    names = tuple(reversed(default_controller_joints('yumi_')))
    params = RealParams(dry_run=False, joint_prefix='yumi_', controller_joints=names)
    prepared = RealExecutor(kin, CellLayout(), params).prepare(
        START, END, states_near_home(prefix='yumi_'), now=0.0)
    assert prepared.trajectory.joint_names == names


def test_missing_stale_or_out_of_limit_joint_states_are_refused(kin):
    executor = RealExecutor(kin, CellLayout(), RealParams(dry_run=False))
    with pytest.raises(PushRefused, match='robl_joint_1 on /joint_states never received'):
        executor.prepare(START, END, JointStateBuffer(), now=0.0)
    with pytest.raises(PushRefused, match='last received 0.50 s ago'):
        executor.prepare(START, END, states_near_home(now=0.0), now=0.5)
    bad = states_near_home()
    bad.update(['robr_joint_2'], [np.radians(60.0)], 0.0)
    with pytest.raises(PushRefused, match='right arm reports joint positions outside'):
        executor.prepare(START, END, bad, now=0.0)
    # dry_run plans from home without joint states (nothing is sent).
    dry = RealExecutor(kin, CellLayout(), RealParams(dry_run=True))
    assert 'from home' in dry.prepare(START, END, JointStateBuffer(), now=0.0).summary


@pytest.mark.parametrize('start, end, words', [
    ((-0.3, 0.0, 0.015), (-0.25, 0.0, 0.015), 'outside the workspace'),
    ((0.0, 0.0, -0.02), (0.05, 0.0, -0.02), 'below the bin floor'),
    ((np.nan, 0.0, 0.015), (0.05, 0.0, 0.015), 'finite'),
    ((0.0, 0.0, 0.015), (0.05, 0.0, 0.03), 'same height'),
])
def test_pushes_outside_the_limits_are_refused(kin, start, end, words):
    executor = RealExecutor(kin, CellLayout(), RealParams(dry_run=False))
    with pytest.raises(PushRefused, match=words):
        executor.prepare(start, end, states_near_home(), now=0.0)


def test_speed_and_position_limits_of_what_is_sent(kin):
    executor = RealExecutor(kin, CellLayout(), RealParams(dry_run=False))
    prepared = executor.prepare(START, END, states_near_home(), now=0.0)
    check_trajectory_limits(prepared.trajectory, kin)
    # The same path in a tenth of the time exceeds a joint speed limit.
    fast = replace(prepared.trajectory, times=prepared.trajectory.times / 10)
    with pytest.raises(PushRefused, match=r'would move at .* above its limit'):
        check_trajectory_limits(fast, kin)
    far = replace(prepared.trajectory, positions=prepared.trajectory.positions + 4.0)
    with pytest.raises(PushRefused, match='leaves its position limits'):
        check_trajectory_limits(far, kin)
    # A plan for joints the controller does not have cannot be sent.
    names = [n for n in default_controller_joints() if n != joint_name(prepared.plan.arm, 7)]
    with pytest.raises(PushRefused, match=f'cannot move the {prepared.plan.arm} arm'):
        trajectory_from_plan(prepared.plan, names, np.zeros(13))


def test_following_the_trajectory_arrives_and_a_stall_holds(kin):
    executor = RealExecutor(kin, CellLayout(), RealParams(dry_run=False))
    states = states_near_home()
    prepared = executor.prepare(START, END, states, now=0.0)
    traj = prepared.trajectory
    tracker = executor.tracker(prepared, t_sent=100.0)
    names = traj.joint_names
    progress = []
    for t in np.arange(0.0, traj.duration + 0.5, 0.02):
        states.update(names, traj.desired(t), 100.0 + t)
        status = tracker.step(100.0 + t, states.positions(names), states.ages(names, 100 + t))
        fb = executor.feedback(prepared, t, states.positions(names))
        if fb is not None:
            progress.append(fb)
        if status.state != RUNNING:
            break
    assert status.state == ARRIVED and t >= traj.duration
    assert progress[0][0] < 0.2 and progress[-1][0] == 1.0
    assert all(b[0] >= a[0] for a, b in zip(progress, progress[1:]))
    # The fingertip of the actual joints is on the push line while pushing.
    tcp = np.array([p[1] for p in progress if p[0] < 1.0])
    assert np.all(np.abs(tcp[:, 2] - 0.015) < 0.003)
    # Joint states stop half way: a fault, then a hold at the last positions.
    tracker = executor.tracker(prepared, t_sent=200.0)
    for t in np.arange(0.0, traj.duration, 0.02):
        if t < traj.duration / 2:
            states.update(names, traj.desired(t), 200.0 + t)
            last = t
        status = tracker.step(200.0 + t, states.positions(names),
                              states.ages(names, 200.0 + t))
        if status.state != RUNNING:
            break
    assert status.state == FAULT and 'stale' in status.message
    assert last + 0.2 - 1e-9 < t <= last + 0.22 + 1e-9
    hold = executor.hold(states)
    assert hold.joint_names == names
    np.testing.assert_array_equal(hold.positions[0], traj.desired(last))
    # What the driver sends: the readings are stale (the arm has moved on since), so
    # every joint is held where the trajectory has it now, not commanded back.
    now = traj.desired(t)
    hold = executor.hold(states, now, 200.0 + t, 0.2)
    np.testing.assert_array_equal(hold.positions[0], now)
    assert np.max(np.abs(now - traj.desired(last))) > 0.0
    fresh = executor.hold(states, now, 200.0 + last + 0.1, 0.2)  # still fresh then
    np.testing.assert_array_equal(fresh.positions[0], traj.desired(last))
    # A joint reading NaN is held where the fallback (the trajectory now) has it, never
    # sent as NaN; without a fallback there is no hold to send.
    broken = traj.desired(last)
    broken[3] = np.nan
    states.update(names, broken, 300.0)
    hold = executor.hold(states, traj.desired(last + 0.1))
    assert np.all(np.isfinite(hold.positions))
    assert hold.positions[0][3] == traj.desired(last + 0.1)[3]
    np.testing.assert_array_equal(np.delete(hold.positions[0], 3), np.delete(broken, 3))
    with pytest.raises(ValueError, match=f'no finite position to hold for .*{names[3]}'):
        executor.hold(states)


def test_joint_velocity_within_the_egm_limit_and_the_speed_override(kin):
    from yumi_driver_sim.driver_params import EGM_SAMPLE_MAX_SPEED
    from yumi_driver_sim.trajectory import check_velocity_limit, retime_for_velocity
    assert EGM_SAMPLE_MAX_SPEED == pytest.approx(np.radians(20.0))
    assert RealParams().max_joint_velocity == EGM_SAMPLE_MAX_SPEED
    states = states_near_home()
    fast = RealExecutor(kin, CellLayout(), RealParams(dry_run=False, max_joint_velocity=10.0))
    free = fast.prepare(START, END, states, now=0.1).trajectory
    slow = RealExecutor(kin, CellLayout(), RealParams(dry_run=False))
    traj = slow.prepare(START, END, states, now=0.1).trajectory

    def speeds(t):
        path = np.vstack([t.start[None], t.positions])
        return np.abs(np.diff(path, axis=0)) / np.diff(np.concatenate([[0.0], t.times]))[:, None]
    np.testing.assert_allclose(traj.positions, free.positions)        # same path
    assert speeds(free).max() > EGM_SAMPLE_MAX_SPEED * 1.5              # the plan is faster
    assert speeds(traj).max() <= EGM_SAMPLE_MAX_SPEED * (1 + 1e-9)
    assert np.all(np.diff(np.concatenate([[0.0], traj.times])) >=
                  np.diff(np.concatenate([[0.0], free.times])) - 1e-12)
    half = retime_for_velocity(traj, EGM_SAMPLE_MAX_SPEED, 0.5)
    np.testing.assert_allclose(half.times, 2.0 * traj.times)
    with pytest.raises(PushRefused, match='above max_joint_velocity 0.349 rad/s'):
        check_velocity_limit(free, EGM_SAMPLE_MAX_SPEED)
    with pytest.raises(ValueError, match=r'speed_override in \(0, 1\], got 1.5'):
        retime_for_velocity(traj, 1.0, 1.5)
    from yumi_driver_sim.driver_params import check_real_params
    with pytest.raises(ValueError, match=r'expected speed_override in \(0, 1\], got 0.0'):
        check_real_params(RealParams(speed_override=0.0))


def test_robot_state_says_why_the_robot_cannot_move():
    from yumi_driver_sim.robot_state import (EGM_ACTION_RUN_JOINT, RobotStateMonitor,
                                             SM_STATE_RUN_EGM_ROUTINE)
    mon = RobotStateMonitor(('T_ROB_L', 'T_ROB_R'), 0.6, ('/rws_client/system_states',
                                                          '/rws_client/sm_addin/runtime_states'))
    assert 'no /rws_client/system_states received yet' in mon.not_ready(0.0)
    egm = (SM_STATE_RUN_EGM_ROUTINE, EGM_ACTION_RUN_JOINT)
    mon.update_system(1.0, True, True, True)
    mon.update_runtime(1.0, [('T_ROB_L', *egm), ('T_ROB_R', *egm)])
    assert mon.not_ready(1.5) == ''
    assert mon.not_ready(1.7).startswith('/rws_client/system_states not received for 0.70 s')
    mon.update_runtime(2.0, [('T_ROB_L', *egm), ('T_ROB_R', *egm)])
    for flags, what in (((False, True, True), 'motors on'), ((True, False, True), 'AUTO mode'),
                        ((True, True, False), 'RAPID running')):
        mon.update_system(2.0, *flags)
        assert mon.not_ready(2.0) == f'RWS reports {what}: false'
    mon.update_system(2.0, True, True, True)
    mon.update_runtime(2.0, [('T_ROB_L', *egm), ('T_ROB_R', 2, 2)])
    assert mon.not_ready(2.0) == ('EGM joint motion not active on T_ROB_R: sm_state IDLE, '
                                  'egm_action NONE')
    mon.update_runtime(2.0, [('T_ROB_L', *egm)])
    assert 'no StateMachine runtime state for RAPID task T_ROB_R' in mon.not_ready(2.0)


def test_a_motion_is_refused_while_the_other_arm_is_over_the_bin(kin):
    """A grasp that failed at the close leaves its arm in the bin; nothing checks the two
    arms against each other, so the other arm does not move until it is home."""
    from yumi_driver_sim.real_executor import idle_arm_reason
    executor = RealExecutor(kin, CellLayout(), RealParams(dry_run=False,
                                                          max_joint_velocity=10.0))
    assert idle_arm_reason(kin, CellLayout(), 'left', YumiKinematics.home('left')) == ''
    states = states_near_home()
    plan_arm = executor.prepare(START, END, states, now=0.0).plan.arm   # near home: planned
    other = 'right' if plan_arm == 'left' else 'left'
    states.update([joint_name(other, n) for n in CHAIN_ORDER], YumiKinematics.ready(other),
                  0.0)                                     # the other arm above the bin
    with pytest.raises(PushRefused, match=f'the {other} arm is over the bin .*bring it '
                                          'home first'):
        executor.prepare(START, END, states, now=0.0)
