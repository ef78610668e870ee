"""driver_node moves only when RWS says the robot can: whole graph, with stand-ins.

driver_node (real, ``dry_run:=false``, ``robot_state_check:=true``) against the 14-joint
controller stand-in and the RWS client stand-in (``tests/standins/rws_client_standin.py``,
abb_ros2's ``rws_client`` names and types). A push is refused while motors are off, AUTO
is off, RAPID stopped or EGM idle, and runs once all hold; losing any one of them
mid-motion holds and fails the push within 1 s of the first state message saying so.
"""

import time

from graph_utils import spin_until
import pytest
from real_cell_utils import Cell, DRIVER, FAULT_BOUND, RWS_STANDIN, stamp, start_standin

pytest.importorskip('abb_robot_msgs', reason='test-only interfaces not built: make setup')
pytestmark = pytest.mark.ros_graph

LIVE = {**DRIVER, 'robot_state_check': True}


def test_motion_only_when_rws_says_the_robot_is_ready(start_node, ros_env, rclpy_node):
    from abb_robot_msgs.msg import SystemState
    from action_msgs.msg import GoalStatus
    start_standin(ros_env)
    start_standin(ros_env, RWS_STANDIN, motors_on=False)
    start_node('yumi_driver_sim', 'driver_node', params=LIVE)
    from abb_rapid_sm_addin_msgs.msg import RuntimeState
    states, runtime = [], []
    rclpy_node.create_subscription(SystemState, '/rws_client/system_states',
                                   lambda m: states.append((time.time(), m)), 50)
    rclpy_node.create_subscription(RuntimeState, '/rws_client/sm_addin/runtime_states',
                                   lambda m: runtime.append((time.time(), m)), 50)
    cell = Cell(rclpy_node, ros_env)
    assert spin_until(rclpy_node, lambda: states, 30.0)
    # The test hears the stand-in before the driver may: until the driver has its first
    # state, a push is refused as 'not received yet' (nothing moves), so it is sent again.
    deadline = time.monotonic() + 30.0
    status, result, _ = cell.result(cell.send())
    while 'received yet' in result.message and time.monotonic() < deadline:
        spin_until(rclpy_node, lambda: False, 0.5)
        status, result, _ = cell.result(cell.send())
    assert not result.success
    assert 'robot not ready: RWS reports motors on: false' in result.message, result.message
    assert cell.trajectories == []                      # nothing was sent
    cell.set_params('rws_client', motors_on=True)
    # Then one at a time: AUTO off, RAPID stopped, EGM idle.
    for off, why in (('auto_mode', 'RWS reports AUTO mode: false'),
                     ('rapid_running', 'RWS reports RAPID running: false'),
                     ('egm', 'EGM joint motion not active on T_ROB_L: sm_state IDLE')):
        cell.set_params('rws_client', **{off: False})
        n = len(states)
        assert spin_until(rclpy_node, lambda: len(states) > n + 1, 5.0)
        status, result, _ = cell.result(cell.send())
        assert not result.success and why in result.message, result.message
        cell.set_params('rws_client', **{off: True})
    n = len(states)
    assert spin_until(rclpy_node, lambda: len(states) > n + 1, 5.0)
    assert cell.trajectories == []
    status, result, _, _ = cell.push()
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    # Each state lost mid-motion (motors off: an e-stop; AUTO off; RAPID stopped; EGM
    # stopped): hold, success=false within 1 s of the first state message saying so.
    for lost, why in (('motors_on', 'motors on: false'), ('auto_mode', 'AUTO mode: false'),
                      ('rapid_running', 'RAPID running: false'),
                      ('egm', 'EGM joint motion not active on T_ROB_L')):
        saying = runtime if lost == 'egm' else states
        for attempt in range(3):
            cell.reset()
            n_traj = len(cell.trajectories)
            handle = cell.send()
            assert spin_until(rclpy_node, lambda: len(cell.trajectories) > n_traj, 10.0)
            spin_until(rclpy_node, lambda: False, 0.5)
            t_set, n_set = time.time(), len(cell.trajectories)
            cell.set_params('rws_client', **{lost: False})
            status, result, t_result = cell.result(handle)
            early = cell.trajectories[n_traj + 1:n_set]   # arrived before t_set
            if not result.success and any(len(m.points) == 1 for _, m in early):
                # The driver held before the state was lost (under load it can plan from
                # joint states older than the reset: a tracking error at the start):
                # nothing was tested; again.
                cell.set_params('rws_client', **{lost: True})
                n = len(states)
                assert spin_until(rclpy_node, lambda: len(states) > n + 1, 5.0)
                continue

            def said_off():
                return [stamp(m) for _, m in saying
                        if stamp(m) >= t_set - 0.01 and not ready(m)]
            # The driver can hear the state before this test's subscription does (a
            # loaded machine): wait for it here, then bound the result by its own stamp.
            assert spin_until(rclpy_node, lambda: bool(said_off()), 5.0), lost
            off = said_off()
            if result.success and off[0] >= t_result - 0.05:
                # The arm arrived before the stand-in said the state was lost (a slow
                # parameter call under load): nothing was tested; again.
                cell.set_params('rws_client', **{lost: True})
                n = len(states)
                assert spin_until(rclpy_node, lambda: len(states) > n + 1, 5.0)
                continue
            break
        assert status == GoalStatus.STATUS_ABORTED and not result.success, (lost, result)
        assert 'robot state lost' in result.message and why in result.message, result.message
        assert 'hold sent' in result.message
        assert t_result - off[0] <= FAULT_BOUND, (lost, t_result - off[0])
        assert spin_until(rclpy_node, lambda: len(cell.trajectories[-1][1].points) == 1, 5.0)
        cell.set_params('rws_client', **{lost: True})
        n = len(states)
        assert spin_until(rclpy_node, lambda: len(states) > n + 1, 5.0)


def ready(msg) -> bool:
    """What a SystemState or RuntimeState message says: may the robot move?"""
    from abb_rapid_sm_addin_msgs.msg import StateMachineState as SM
    if hasattr(msg, 'motors_on'):
        return msg.motors_on and msg.auto_mode and msg.rapid_running
    return all(s.sm_state == SM.SM_STATE_RUN_EGM_ROUTINE and
               s.egm_action == SM.EGM_ACTION_RUN_JOINT for s in msg.state_machines)


def test_lost_rws_connection_holds_within_a_second(start_node, ros_env, rclpy_node):
    from action_msgs.msg import GoalStatus
    from abb_robot_msgs.msg import SystemState
    start_standin(ros_env)
    start_standin(ros_env, RWS_STANDIN)
    start_node('yumi_driver_sim', 'driver_node', params=LIVE)
    states = []
    rclpy_node.create_subscription(SystemState, '/rws_client/system_states',
                                   lambda m: states.append(m), 50)
    cell = Cell(rclpy_node, ros_env)
    assert spin_until(rclpy_node, lambda: len(states) > 2, 30.0)
    # Refused as 'not received yet' until the driver has the stand-in's first state: sent
    # again then (nothing moved).
    deadline = time.monotonic() + 30.0
    while True:
        handle = cell.send()
        if spin_until(rclpy_node, lambda: cell.trajectories, 10.0):
            break
        status, result, _ = cell.result(handle)
        assert 'received yet' in result.message and time.monotonic() < deadline, result.message
    cell.set_params('rws_client', publish=False)
    status, result, t_result = cell.result(handle)
    assert status == GoalStatus.STATUS_ABORTED and not result.success
    assert 'system_states not received for' in result.message, result.message
    # The last state came at most one polling period before the stop; 0.6 s timeout.
    assert t_result - stamp(states[-1]) <= 0.6 + FAULT_BOUND
