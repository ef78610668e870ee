"""driver_node's parameters without a graph: defaults, validation, the runtime policy."""

from push_sim.camera import CameraParams
import pytest
from yumi_driver_sim.driver_params import (check_driver_params, check_place_param,
                                           default_controller_joints, DriverParams,
                                           real_params_from_values, RealParams,
                                           runtime_change_error, sim_time_error)
from yumi_driver_sim.sim_params import camera_params_from_values, sim_params_from_values, SimParams
from yumi_motion.cell_layout import CellLayout


def test_only_the_modes_runtime_parameters_change():
    assert runtime_change_error(['heap_seed', 'n_objects', 'use_sim_time'], 'sim') == ''
    assert runtime_change_error(['path_tolerance', 'goal_tolerance', 'goal_time_slack',
                                 'joint_state_timeout'], 'real') == ''
    for name, mode in (('max_push_speed', 'sim'), ('mode', 'real'), ('dry_run', 'real'),
                       ('workspace_min', 'sim'), ('heap_seed', 'real'),
                       ('controller_joints', 'real'), ('path_tolerance', 'sim')):
        reason = runtime_change_error([name], mode)
        assert reason.startswith(f'{name} is read at start-up; restart the node')


def test_sim_params_validation():
    params = sim_params_from_values({'heap_seed': 3, 'n_objects': 0}, SimParams())
    assert (params.heap_seed, params.n_objects) == (3, 0)
    with pytest.raises(ValueError, match='expected n_objects a non-negative integer'):
        sim_params_from_values({'n_objects': -1}, SimParams())
    with pytest.raises(ValueError, match='heap_seed'):
        sim_params_from_values({'heap_seed': 1.5}, SimParams())
    assert SimParams().min_goal_time == 0.0
    assert sim_params_from_values({'min_goal_time': 3.0}, SimParams()).min_goal_time == 3.0
    for value in (-0.1, 61.0, float('nan')):
        with pytest.raises(ValueError, match=r'expected min_goal_time in \[0, 60\] s, got'):
            sim_params_from_values({'min_goal_time': value}, SimParams())


def test_scan_multiplier_defaults_to_one_and_is_range_checked():
    assert CameraParams().scan_multiplier == 1
    assert camera_params_from_values({'scan_multiplier': 3}).scan_multiplier == 3
    for value in (0, -1, 65, 2.5, True):
        with pytest.raises(ValueError, match=r'expected scan_multiplier an integer in '
                                             r'\[1, 64\], got'):
            camera_params_from_values({'scan_multiplier': value})


@pytest.mark.ros_graph
def test_sim_driver_node_refuses_scan_multiplier_0(ros_domain_id):
    """The real node object: a bad scan_multiplier ends the start-up with the reason,
    before a simulated cell is built."""
    import rclpy
    from rclpy.parameter import Parameter
    from yumi_driver_sim.sim_node import SimDriverNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        with pytest.raises(ValueError, match=r'expected scan_multiplier an integer in '
                                             r'\[1, 64\], got 0'):
            SimDriverNode(context=context, parameter_overrides=[
                Parameter('scan_multiplier', value=0)])
        node = SimDriverNode(context=context, parameter_overrides=[
            Parameter('scan_multiplier', value=3), Parameter('width', value=64),
            Parameter('height', value=48), Parameter('load_heap_on_start', value=False)])
        try:
            assert node.sim.camera.scan_multiplier == 3
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros_graph
def test_driver_node_refuses_a_place_pose_in_the_bin_at_start(ros_domain_id):
    """Both modes' node objects: a place_pose inside the bin ends the start-up with the
    reason, before a simulated cell or the kinematics are built."""
    import rclpy
    from rclpy.parameter import Parameter
    from yumi_driver_sim.real_node import RealDriverNode
    from yumi_driver_sim.sim_node import SimDriverNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        for cls, mode in ((SimDriverNode, 'sim'), (RealDriverNode, 'real')):
            with pytest.raises(ValueError, match=r'place_pose point \[0.0, 0.0, 0.15\] is '
                                                 r'inside the bin'):
                cls(context=context, parameter_overrides=[
                    Parameter('mode', value=mode),
                    Parameter('place_pose', value=[0.0, 0.0, 0.15, 1.0, 0.0, 0.0, 0.0])])
    finally:
        rclpy.try_shutdown(context=context)


def test_real_params_defaults_and_validation():
    params = RealParams()
    assert params.dry_run is True and params.joint_state_timeout <= 0.2
    assert params.goal_tolerance == 0.01
    assert params.trajectory_topic == '/joint_trajectory_controller/joint_trajectory'
    assert params.joints() == tuple([f'robl_joint_{n}' for n in range(1, 8)]
                                    + [f'robr_joint_{n}' for n in range(1, 8)])
    assert RealParams(joint_prefix='yumi_').joints()[0] == 'yumi_robl_joint_1'
    assert default_controller_joints('p_')[-1] == 'p_robr_joint_7'
    top = real_params_from_values({'path_tolerance': 1.0, 'joint_state_timeout': 1.0,
                                   'goal_time_slack': 10.0, 'monitor_rate': 10.0}, params)
    assert top.path_tolerance == 1.0 and top.monitor_rate == 10.0  # bounds inclusive
    tight = real_params_from_values({'path_tolerance': 0.05}, params)
    assert tight.path_tolerance == 0.05 and params.path_tolerance == 0.2
    for values, words in (({'goal_tolerance': 0.0}, 'goal_tolerance > 0'),
                          ({'path_tolerance': 0.005}, 'goal_tolerance < path_tolerance'),
                          ({'joint_state_timeout': float('nan')}, 'joint_state_timeout'),
                          ({'goal_time_slack': -1.0}, 'goal_time_slack >= 0'),
                          # Upper bounds: beyond them a check means nothing.
                          ({'path_tolerance': 10.0}, 'expected path_tolerance <= 1, got 10'),
                          ({'goal_tolerance': 0.15}, 'expected goal_tolerance <= 0.1'),
                          ({'joint_state_timeout': 3.0}, 'joint_state_timeout <= 1, got 3'),
                          ({'robot_state_timeout': 2.0}, 'robot_state_timeout <= 1'),
                          ({'goal_time_slack': 60.0}, 'goal_time_slack <= 10'),
                          ({'monitor_rate': 2.0},
                           r'expected monitor_rate in \[10, 1000\] Hz, got 2.0'),
                          ({'controller_joints': ['a', 'a']}, 'distinct'),
                          ({'trajectory_topic': ''}, 'non-empty trajectory_topic')):
        with pytest.raises(ValueError, match=words):
            real_params_from_values(values, params)


def test_driver_params_validation():
    assert check_driver_params(DriverParams(mode='real')).mode == 'real'
    with pytest.raises(ValueError, match="expected mode 'sim' or 'real', got 'robot'"):
        check_driver_params(DriverParams(mode='robot'))
    with pytest.raises(ValueError, match='non-empty bin_frame'):
        check_driver_params(DriverParams(bin_frame=''))


def test_place_pose_default_is_outside_the_bin_and_checked_against_the_layout():
    layout = CellLayout()
    assert check_place_param(DriverParams().place_pose, layout) == DriverParams().place_pose
    # Both modes may change it at run time (the next grasp uses it).
    assert runtime_change_error(['place_pose'], 'sim') == ''
    assert runtime_change_error(['place_pose'], 'real') == ''
    with pytest.raises(ValueError, match='inside the bin'):
        check_place_param([0.0, 0.0, 0.15, 1.0, 0.0, 0.0, 0.0], layout)
    with pytest.raises(ValueError, match="outside the layout's place limits"):
        check_place_param([0.0, -0.22, 0.15, 1.0, 0.0, 0.0, 0.0],
                          CellLayout(place_min=(-0.45, -0.2, 0.05)))
    with pytest.raises(ValueError, match='7 numbers'):
        check_place_param(['a'] * 7, layout)


def test_diagnostics_levels_of_both_modes():
    """Real: STALE after max(2 s, joint_state_timeout) without /joint_states. Sim: the
    goals are the input and an idle driver is never STALE."""
    from push_core.health import HealthMonitor, OK, STALE, WARN
    from yumi_driver_sim.real_node import diagnostics_stale_after, JOINT_STATES_STALE_AFTER
    assert diagnostics_stale_after(RealParams()) == JOINT_STATES_STALE_AFTER == 2.0
    assert diagnostics_stale_after(RealParams(joint_state_timeout=3.5)) == 3.5
    real = HealthMonitor('joint state', 2.0, stale_from='arrival')
    real.start(0)
    for k in range(125):
        real.input(k * 8_000_000, k * 8_000_000)
    assert real.report(1_000_000_000).level == OK
    assert dict(real.report(1_000_000_000).values)['joint state rate (Hz)'] == '125.00'
    assert real.report(3_000_000_000).level == STALE
    sim = HealthMonitor('goal', float('inf'), stale_from='arrival')
    sim.start(0)
    assert sim.report(10**15).level == OK
    sim.input(1, 1)
    sim.processed(2.5, 2, 'push refused: push height 0.5 m above the bin floor')
    report = sim.report(3)
    assert report.level == WARN and 'push height' in report.message
    values = dict(report.values)
    assert values['last processing time (ms)'] == '2500.0' and values['refused'] == '1'
    assert sim.report(10**15).level == OK


class _ControllerGoal:
    """A follow_joint_trajectory goal handle: accepted, counts its cancels."""

    accepted = True

    def __init__(self):
        self.cancels = 0

    def cancel_goal_async(self):
        self.cancels += 1

    def get_result_async(self):
        from types import SimpleNamespace
        return SimpleNamespace(add_done_callback=lambda _: None)


def test_a_controller_goal_accepted_after_its_run_failed_is_cancelled(monkeypatch):
    """use_action: the hold of a failed run may go out before the controller's answer to
    the goal; that goal is cancelled when the answer comes, or it plays after the hold."""
    import threading
    from types import SimpleNamespace
    from yumi_driver_sim import real_node
    from yumi_driver_sim.real_node import _Run, RealDriverNode
    monkeypatch.setattr(real_node.conversions, 'trajectory_msg_from_controller',
                        lambda traj: traj)
    holds = []
    node = SimpleNamespace(_run_lock=threading.Lock(), states=None, _now=lambda: 0.0,
                           traj_pub=SimpleNamespace(publish=holds.append),
                           real=SimpleNamespace(hold=lambda *args: 'hold'),
                           _on_action_result=lambda run, future: None)

    def run():
        return _Run(None, SimpleNamespace(desired=lambda t: None), None,
                    SimpleNamespace(t_sent=0.0, tolerances=SimpleNamespace(state_timeout=0.2)),
                    threading.Event())

    def answer(handle):
        return SimpleNamespace(result=lambda: handle)
    for failed_first in (True, False):      # the hold before or after the answer
        r, goal = run(), _ControllerGoal()
        if failed_first:
            RealDriverNode._finish(node, r, False, 'canceled')
            RealDriverNode._on_goal_response(node, r, answer(goal))
        else:
            RealDriverNode._on_goal_response(node, r, answer(goal))
            RealDriverNode._finish(node, r, False, 'canceled')
        assert goal.cancels == 1 and r.outcome == (False, 'canceled; hold sent')
    assert holds == ['hold', 'hold']
    r, goal = run(), _ControllerGoal()      # arrived: the goal is the controller's to end
    RealDriverNode._finish(node, r, True, 'arrived', hold=False)
    RealDriverNode._on_goal_response(node, r, answer(goal))
    assert goal.cancels == 0 and len(holds) == 2


def _grasping_driver(send, path_from, dry_run=False):
    """A RealDriverNode stand-in with what run_grasp reads: ``send(phase)`` answers each
    trajectory (or raises), ``path_from(which)`` builds the lift, place and return."""
    from types import SimpleNamespace
    import numpy as np
    sent = []

    def traj(name):
        return SimpleNamespace(name=name, duration=1.0)
    prepared = SimpleNamespace(plan=SimpleNamespace(arm='left'), summary='suction',
                               duration=lambda: 4.0, approach=traj('approach'),
                               lift=traj('lift'), place=traj('place'), ret=traj('return'))

    def send_and_follow(_goal, trajectory, _on_progress):
        sent.append(trajectory.name)
        return send(trajectory.name)
    node = SimpleNamespace(
        params=SimpleNamespace(dry_run=dry_run, wait_for_execution=True,
                               sg_target_is_gap=False, sg_task_left='T_ROB_L',
                               sg_task_right='T_ROB_R', gripper_timeout=1.0,
                               gripper_time=0.0),
        _action_error='', common=SimpleNamespace(place_pose=[0.0, -0.22, 0.15, 0, 0, 0, 1]),
        real=SimpleNamespace(prepare_grasp=lambda *a, **k: prepared, joint_names=['j'],
                             path_from=lambda plan, which, q: path_from(which)),
        states=SimpleNamespace(positions=lambda names: np.zeros(len(names))),
        _gripper=SimpleNamespace(run=lambda task, steps, timeout: (True, 'ran')),
        _verify_jaws=lambda task, target: (True, 'read back'),
        robot_not_ready=lambda: '', _ensure_gripper_initialised=lambda: (True, 'ok'),
        publish_grasp_feedback=lambda *a: None, _send_and_follow=send_and_follow,
        _where=lambda: '/topic', _now=lambda: 0.0,
        get_logger=lambda: SimpleNamespace(info=lambda *a: None))
    return node, sent


def test_a_refusal_after_the_approach_is_that_phases_failure_not_grasp_refused():
    """'grasp refused' means nothing moved (the cycle goes on after it); a lift refused
    from where the arm is, the robot not ready for the place, come after the approach."""
    from types import SimpleNamespace
    from yumi_driver_sim.real_node import RealDriverNode
    from yumi_motion.push_motion import PushRefused
    goal = SimpleNamespace(is_cancel_requested=False)

    def limit(which):
        if which == 'lift':
            raise PushRefused('joint 3 beyond its limit from here')
        return SimpleNamespace(name=which, duration=1.0)
    node, sent = _grasping_driver(lambda phase: (True, 'arrived'), limit)
    ok, message = RealDriverNode.run_grasp(node, goal, 'suction', [0, 0, 0.05],
                                           [0, 0, 0, 1], 0.0)
    assert not ok and sent == ['approach']
    assert message.startswith('grasp failed during the lift (suction on /topic): the lift '
                              'was refused (joint 3 beyond its limit from here)')

    def not_ready(phase):
        if phase == 'place':
            raise PushRefused('robot not ready: motors off')
        return True, 'arrived'
    node, sent = _grasping_driver(not_ready, lambda which: SimpleNamespace(name=which,
                                                                           duration=1.0))
    ok, message = RealDriverNode.run_grasp(node, goal, 'suction', [0, 0, 0.05],
                                           [0, 0, 0, 1], 0.0)
    assert not ok and sent == ['approach', 'lift', 'place']
    assert 'the place was refused (robot not ready: motors off)' in message
    # Refused before the approach moved: raised, so the goal answers 'grasp refused: ...'.

    def approach_refused(phase):
        raise PushRefused('robot not ready: motors off')
    node, sent = _grasping_driver(approach_refused, limit)
    with pytest.raises(PushRefused, match='motors off'):
        RealDriverNode.run_grasp(node, goal, 'suction', [0, 0, 0.05], [0, 0, 0, 1], 0.0)


def test_a_dry_run_grasp_refuses_a_width_the_jaws_cannot_open_to():
    from types import SimpleNamespace
    from yumi_driver_sim.real_node import RealDriverNode
    node, _ = _grasping_driver(lambda phase: (True, 'arrived'), None, dry_run=True)
    with pytest.raises(ValueError):
        RealDriverNode.run_grasp(node, SimpleNamespace(is_cancel_requested=False),
                                 'parallel_jaw', [0, 0, 0.05], [0, 0, 0, 1], 0.2)


def test_real_mode_refuses_sim_time():
    assert sim_time_error('sim', True) == '' and sim_time_error('real', False) == ''
    assert 'use_sim_time must be false in real mode' in sim_time_error('real', True)


def test_the_jaws_are_read_back_until_they_reach_the_target_or_the_timeout():
    """MOVE_TO runs with \\NoWait: the first read may see the fingers still moving."""
    from types import SimpleNamespace
    from yumi_driver_sim.real_node import RealDriverNode

    def node(reads):
        values = iter(reads)
        return SimpleNamespace(
            params=SimpleNamespace(sg_position_symbol='jaw', sg_position_module='TRobSG',
                                   gripper_timeout=0.3, sg_position_tolerance=1.0),
            _gripper=SimpleNamespace(read_num=lambda *a: next(values)))
    moving = [(True, 5.0, 'ok'), (True, 12.0, 'ok'), (True, 19.6, 'ok')]
    ok, message = RealDriverNode._verify_jaws(node(moving), 'T_ROB_L', 20.0)
    assert ok and 'jaws read back at 19.6 mm' in message
    blocked = [(True, 17.0, 'ok')] * 100
    ok, message = RealDriverNode._verify_jaws(node(blocked), 'T_ROB_L', 20.0)
    assert not ok and 'jaws at 17.0 mm read back, commanded 20.0 mm' in message
    ok, message = RealDriverNode._verify_jaws(node([(False, float('nan'), 'no answer')]),
                                              'T_ROB_L', 20.0)
    assert not ok and 'reading the jaws back: no answer' in message
