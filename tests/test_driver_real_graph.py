"""driver_node mode real against the 14-joint controller STAND-IN, whole graph.

A real driver_node process (``dry_run:=false``) sends its trajectories to
``tests/standins/yumi_controller_standin.py``, a separate process behaving as abb_ros2's
joint_trajectory_controller and joint_state_broadcaster (partial trajectories
rejected, full ones interpolated, /joint_states at 125 Hz), which is told to stall,
stick or lag. A push succeeds only when /joint_states arrived; each fault ends it with
``success=false`` within 1 s of the fault, measured here: from the stamps the driver
and the stand-in put on their messages (ROS time, this machine's clock) to the moment
the result reached the test (which only adds the test's own delay).
"""

import time

from graph_utils import spin_until
import numpy as np
import pytest
from real_cell_utils import (Cell, DRIVER, FAULT_BOUND, first_time_above, positions,
                             push_goal, start_standin, trajectory, yumi_home)

pytestmark = [pytest.mark.ros_graph, pytest.mark.real_time]


def test_real_push_succeeds_only_on_arrival(start_node, ros_env, rclpy_node):
    from action_msgs.msg import GoalStatus
    from yumi_driver_sim.conversions import positions_from_trajectory_msg
    start_standin(ros_env)
    start_node('yumi_driver_sim', 'driver_node', params=DRIVER)
    cell = Cell(rclpy_node, ros_env)
    status, result, t_result, (t_traj, msg) = cell.push()
    first = msg
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert 'trajectory executed' in result.message and 'arrived' in result.message
    names, _, _, duration = trajectory(msg, yumi_home())
    assert names == [f'rob{s}_joint_{n}' for s in 'lr' for n in range(1, 8)]
    # Not before the trajectory's end; arrival seen soon after it.
    assert duration - 0.05 <= t_result - t_traj <= duration + FAULT_BOUND
    final = np.array(msg.points[-1].positions)
    last = cell.state_at(t_result)
    assert np.max(np.abs(positions(last, names)[:7] - final[:7])) <= 0.01
    assert len(cell.trajectories) == 1  # no hold after a success
    # The arm lags 0.1 s (tolerated: path_tolerance raised to its upper bound, 1 rad;
    # this push's transit moves up to about 5 rad/s, so the lag peaks near 0.55 rad):
    # success only after arrival.
    cell.set_params('driver_node', path_tolerance=1.0, goal_time_slack=1.0)
    cell.set_params('joint_trajectory_controller', fault='lag', lag=0.1)
    status, result, t_result, (t_traj, msg) = cell.push()
    assert result.success, result.message
    duration = trajectory(msg, yumi_home())[3]
    assert duration + 0.1 - 0.05 <= t_result - t_traj <= duration + 0.1 + FAULT_BOUND, \
        result.message
    # Lagging beyond the slack is not arrival: it fails, naming the joint.
    cell.reset()
    cell.set_params('driver_node', goal_time_slack=0.02)
    cell.set_params('joint_trajectory_controller', fault='lag', lag=0.1)
    status, result, t_result, (t_traj, msg) = cell.push()
    duration = trajectory(msg, yumi_home())[3]
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    assert 'did not arrive: robl_joint_' in result.message and 'hold sent' in result.message
    assert duration + 0.02 <= t_result - t_traj <= duration + 0.02 + FAULT_BOUND
    # speed_override set at run time: the same push from home, on the same path, every
    # segment twice as long; success again only on arrival.
    cell.reset()
    cell.set_params('driver_node', speed_override=0.5, goal_time_slack=0.5)
    status, result, t_result, (t_traj, slow) = cell.push()
    assert result.success, result.message
    _, q_full, t_full = positions_from_trajectory_msg(first)
    _, q_slow, t_slow = positions_from_trajectory_msg(slow)
    np.testing.assert_allclose(q_slow, q_full, atol=1e-6)
    np.testing.assert_allclose(t_slow, 2.0 * t_full, atol=1e-6)
    assert t_slow[-1] - 0.05 <= t_result - t_traj <= t_slow[-1] + FAULT_BOUND


def test_real_faults_fail_within_a_second_and_hold(start_node, ros_env, rclpy_node):
    from action_msgs.msg import GoalStatus
    start_standin(ros_env)
    start_node('yumi_driver_sim', 'driver_node', params=DRIVER)
    cell = Cell(rclpy_node, ros_env)
    home = yumi_home()
    tolerance = 0.2  # path_tolerance, the default
    # Stall: /joint_states stop 1 s into the motion.
    cell.set_params('joint_trajectory_controller', fault='stall', fault_after=1.0)
    status, result, t_result, (t_traj, msg) = cell.push()
    t_last = cell.states[-1][0]
    assert not result.success and 'joint states stale' in result.message
    assert 'hold sent' in result.message
    assert 0.9 <= t_last - t_traj <= 1.3 and 0.2 <= t_result - t_last <= FAULT_BOUND
    assert spin_until(rclpy_node, lambda: len(cell.trajectories) == 2, 5.0)
    hold = cell.trajectories[1][1]
    assert hold.joint_names == msg.joint_names and len(hold.points) == 1
    # The last readings are stale (the arm moved on after them): the hold is where the
    # trajectory has the arm when the fault is seen, not back at the last reading.
    names, desired, grid, _ = trajectory(msg, home)
    held = np.array(hold.points[0].positions)
    nearest = grid[int(np.argmin(np.abs(desired - held[None]).max(axis=1)))]
    assert np.abs(desired - held[None]).max(axis=1).min() <= 5e-3  # 1 ms grid
    assert t_last - t_traj + 0.15 <= nearest <= t_result - t_traj + 0.05, (nearest, t_last)
    stale = positions(cell.states[-1][1], hold.joint_names)
    assert np.max(np.abs(held - stale)) > 1e-3
    # Stick and lag: the fault is when the desired path leaves the tolerance.
    for fault, lag, words in (('stick', 0.0, 'tracking error'), ('lag', 0.5, 'tracking error')):
        cell.reset()
        cell.set_params('joint_trajectory_controller', fault=fault, fault_after=0.0, lag=lag)
        status, result, t_result, (t_traj, msg) = cell.push()
        assert status == GoalStatus.STATUS_ABORTED and not result.success
        assert words in result.message and 'robl_joint_' in result.message, result.message
        names, desired, grid, _ = trajectory(msg, home)
        actual = np.repeat(np.array(home)[None], len(grid), 0) if fault == 'stick' else \
            np.stack([np.interp(grid - lag, grid, desired[:, j]) for j in range(14)], 1)
        t_fault = first_time_above(np.abs(desired - actual), grid, tolerance)
        assert -0.1 <= t_result - t_traj - t_fault <= FAULT_BOUND, (fault, t_fault)
        assert spin_until(rclpy_node, lambda: len(cell.trajectories[-1][1].points) == 1, 5.0)
    # Cancel 1 s into the motion: canceled within 1 s, a hold, the arm stays there.
    cell.reset()
    n = len(cell.trajectories)
    handle = cell.send()
    assert spin_until(rclpy_node, lambda: len(cell.trajectories) > n, 10.0)
    spin_until(rclpy_node, lambda: time.time() > cell.trajectories[n][0] + 1.0, 5.0)
    second = cell.client.send_goal_async(push_goal())
    assert spin_until(rclpy_node, second.done, 10.0) and not second.result().accepted
    t_cancel = time.time()
    cancel = handle.cancel_goal_async()
    status, result, t_result = cell.result(handle)
    assert spin_until(rclpy_node, cancel.done, 5.0)
    assert status == GoalStatus.STATUS_CANCELED and not result.success
    assert result.message.endswith('canceled; hold sent')
    assert t_result - t_cancel <= FAULT_BOUND
    assert spin_until(rclpy_node, lambda: len(cell.trajectories) == n + 2, 5.0)
    hold = cell.trajectories[n + 1][1]
    assert hold.joint_names == cell.trajectories[n][1].joint_names and len(hold.points) == 1
    spin_until(rclpy_node, lambda: time.time() > t_result + 0.5, 2.0)
    still = positions(cell.states[-1][1], hold.joint_names)
    np.testing.assert_allclose(still, hold.points[0].positions, atol=1e-9)


def test_partial_trajectory_is_rejected_by_the_controller(start_node, ros_env, rclpy_node):
    """controller_joints misses a joint: the controller rejects it, the arm never moves."""
    standin = start_standin(ros_env)
    joints = [f'rob{s}_joint_{n}' for s in 'lr' for n in range(1, 8)][:13]
    start_node('yumi_driver_sim', 'driver_node',
               params={**DRIVER, 'arm': 'left', 'controller_joints': joints})
    cell = Cell(rclpy_node, ros_env)
    status, result, t_result, (t_traj, msg) = cell.push()
    assert not result.success and 'tracking error' in result.message
    assert len(msg.joint_names) == 13
    assert "Joints on incoming trajectory don't match the controller joints." in \
        ros_env.log_text(standin)
    home = yumi_home()[:13]
    _, desired, grid, _ = trajectory(msg, home)
    t_fault = first_time_above(np.abs(desired - np.array(home)), grid, 0.2)
    assert -0.1 <= t_result - t_traj - t_fault <= FAULT_BOUND


def test_real_grasp_places_releases_and_returns_home(start_node, ros_env, rclpy_node):
    """A live grasp against both stand-ins: approach, close, lift, place at place_pose,
    release, return home; every motion a trajectory the controller stand-in followed to
    arrival, every gripper step an RWS call, the grippers initialised first, the jaws read
    back; blocked jaws and an unreachable place_pose are refused before anything moves."""
    pytest.importorskip('abb_robot_msgs', reason='test-only interfaces not built: make setup')
    from push_interfaces.action import ExecuteGrasp
    from rclpy.action import ActionClient
    from real_cell_utils import RWS_STANDIN
    start_standin(ros_env)
    rws = start_standin(ros_env, RWS_STANDIN)
    driver = start_node('yumi_driver_sim', 'driver_node', params={
        **DRIVER, 'robot_state_check': True, 'gripper': 'rws_smart_gripper',
        'gripper_time': 0.1, 'sg_position_module': 'TRobSG', 'sg_position_symbol': 'jaw'})
    cell = Cell(rclpy_node, ros_env)
    client = ActionClient(rclpy_node, ExecuteGrasp, '/execute_grasp')
    assert spin_until(rclpy_node, client.server_is_ready, 30.0)

    def grasp():
        goal = ExecuteGrasp.Goal()
        goal.grasp.kind, goal.grasp.width = 'parallel_jaw', 0.03
        goal.grasp.pose.position.x, goal.grasp.pose.position.y = 0.05, 0.03
        goal.grasp.pose.position.z = 0.04
        o = goal.grasp.pose.orientation   # jaw axis bin y, approach straight down
        o.x, o.y, o.z, o.w = 0.7071067811865476, 0.7071067811865475, 0.0, 0.0
        feedback = []
        sent = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(
            m.feedback.phase))
        assert spin_until(rclpy_node, sent.done, 30.0) and sent.result().accepted
        done = sent.result().get_result_async()
        assert spin_until(rclpy_node, done.done, 120.0)
        return done.result().result, feedback, time.time()

    # Until the driver has the stand-in's first RWS state, a grasp is refused before
    # anything moves ('no /rws_client/system_states received yet'): sent again then.
    deadline = time.monotonic() + 30.0
    result, feedback, t_result = grasp()
    while 'received yet' in result.message and time.monotonic() < deadline:
        spin_until(rclpy_node, lambda: False, 0.5)
        result, feedback, t_result = grasp()
    assert result.success, result.message
    assert ('placed at place_pose [0.0, -0.22, 0.15] m (bin frame), released, returned home'
            in result.message)
    # Feedback is a topic: phases sent just before the result can arrive after it and are
    # then dropped by the client, so what came is checked for order, not for its tail.
    order = ['approach', 'close', 'lift', 'place', 'release', 'return']
    spin_until(rclpy_node, lambda: feedback and feedback[-1] == 'return', 5.0)
    seen = [p for i, p in enumerate(feedback) if i == 0 or p != feedback[i - 1]]
    assert seen == order[:len(seen)] and len(seen) >= 3, feedback
    # Four motions (approach, lift, place, return), each sent after the previous arrived,
    # no hold; the return ends at home, where /joint_states put the arm.
    assert spin_until(rclpy_node, lambda: len(cell.trajectories) >= 4, 5.0)
    assert len(cell.trajectories) == 4
    names, _, _, _ = trajectory(cell.trajectories[-1][1], yumi_home())
    final = np.array(cell.trajectories[-1][1].points[-1].positions)
    np.testing.assert_allclose(final, yumi_home(), atol=1e-6)
    last = cell.state_at(t_result)
    assert np.max(np.abs(positions(last, names) - final)) <= 0.01
    # The gripper: opened (MOVE_TO 20 mm), closed (GRIP_IN), opened again to release.
    log = ros_env.log_text(rws)
    commands = [line.split('set_sg_command T_ROB_L ')[1].split()[0]
                for line in log.splitlines() if 'set_sg_command T_ROB_L ' in line]
    # Before it, once, both SmartGrippers initialised (3) and calibrated (4); the opening
    # was read back (sg_position_symbol) and is in the result.
    assert commands == ['3', '4', '5', '6', '5'], commands
    # Each one run on its own (TRobSG keeps one command per task: INITIALIZE set and then
    # overwritten by CALIBRATE before a run would never run).
    ran = [line.split('run_sg_routine T_ROB_L ')[1].split()[0]
           for line in log.splitlines() if 'run_sg_routine T_ROB_L ' in line]
    assert ran == ['3', '4', '5', '6', '5'], ran
    right = [line.split('set_sg_command T_ROB_R ')[1].split()[0]
             for line in log.splitlines() if 'set_sg_command T_ROB_R ' in line]
    assert right == ['3', '4'], right
    assert 'SmartGrippers initialised and calibrated on T_ROB_L, T_ROB_R' in \
        ros_env.log_text(driver)
    assert 'jaws read back at 20.0 mm (commanded 20.0 mm)' in result.message
    # Jaws that stop 3 mm short of the target (blocked fingers; RWS still answers
    # success): the read-back fails the grasp before anything moves.
    cell.set_params('rws_client', jaw_offset=3.0)
    result, _, _ = grasp()
    assert not result.success and 'grasp failed opening the gripper' in result.message
    assert 'jaws at 23.0 mm read back, commanded 20.0 mm' in result.message, result.message
    assert len(cell.trajectories) == 4
    cell.set_params('rws_client', jaw_offset=0.0)
    # A place_pose within the limits that neither arm reaches from this grasp: refused
    # before anything moves, naming it.
    cell.set_params('driver_node', place_pose=[0.0, 0.22, 0.15, 1.0, 0.0, 0.0, 0.0])
    result, _, _ = grasp()
    assert not result.success and 'cannot reach the place_pose' in result.message
    assert len(cell.trajectories) == 4
