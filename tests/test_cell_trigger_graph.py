"""The cell's day one through the graph: a software-triggered PhoXi and a ready robot.

Stand-ins for the hardware drivers only, each with the real names and types: the PhoXi
(``tests/standins/phoxi_standin.py --trigger``: node ``phoxi_camera``, ``points`` ->
``/points``, ``~/trigger_frame`` of ``phoxi_camera_msgs/srv/TriggerFrame``), abb_ros2's
14-joint controller and its RWS client (controller state, SmartGripper services). The
installed nodes between them: ``segmentation_node`` on ``/points``, ``grasp_quality_node``,
``planner_node``, ``driver_node`` (real, live, ``robot_state_check`` and the SmartGripper
over RWS) and ``cell_cycle_node`` triggering the PhoXi after every motion.
"""

import re
import subprocess
import sys

from conftest import INSTALL
from graph_utils import spin_until, start_cycle
import pytest
from real_cell_utils import DRIVER, RWS_STANDIN, STANDINS, start_standin

pytest.importorskip('phoxi_camera_msgs', reason='test-only interfaces not built: make setup')
pytestmark = pytest.mark.ros_graph

MAX_ACTIONS = 2


def params_file(pkg, name):
    return ['--params-file', str(INSTALL / pkg / 'share' / pkg / 'config' / name)]


def start_phoxi(ros_env, *mode):
    """The PhoXi stand-in as node phoxi_camera on /points; ``mode``: its --trigger or --rate."""
    log = open(ros_env.log_dir / 'phoxi.log', 'w')
    proc = subprocess.Popen(
        [sys.executable, str(STANDINS / 'phoxi_standin.py'), *mode, '--topic', 'points',
         '--width', '256', '--height', '192', '--objects', '3', '--seed', '1'],
        env=ros_env.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    proc.log_file, proc.log_path = log, log.name
    ros_env.processes.append(proc)
    return proc


def start_cell(start_node, ros_env, **cycle_params):
    """The stand-ins for the arm and RWS, and our nodes: (driver, cycle) processes."""
    start_standin(ros_env)
    start_standin(ros_env, RWS_STANDIN)
    driver = start_node('yumi_driver_sim', 'driver_node', params={
        **DRIVER, 'robot_state_check': True, 'gripper': 'rws_smart_gripper',
        'gripper_time': 0.1, 'sg_position_module': 'TRobSG', 'sg_position_symbol': 'jaw'})
    start_node('push_perception', 'segmentation_node',
               *params_file('push_perception', 'segmentation.yaml'),
               '-r', '/camera/points:=/points')
    start_node('grasp_quality', 'grasp_quality_node',
               *params_file('grasp_quality', 'grasp_quality.yaml'))
    start_node('push_planner', 'planner_node', *params_file('push_planner', 'planner.yaml'))
    cycle = start_node('push_cell', 'cell_cycle_node',
                       *params_file('push_cell', 'cell_cycle.yaml'), params={
                           'max_actions': MAX_ACTIONS, 'scene_timeout': 60.0,
                           **cycle_params})
    return driver, cycle


def run_cycle(rclpy_node, ros_env, before_start=None):
    """Start the cycle once every node is up; the last CycleStatus, state 'stopped'."""
    from push_interfaces.msg import CycleStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile
    statuses = []
    latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy_node.create_subscription(CycleStatus, '/cell_cycle/status', statuses.append, latched)
    assert spin_until(rclpy_node, lambda: ros_env.check_alive() or statuses, 60.0)
    if before_start is not None:
        before_start()
    started = start_cycle(rclpy_node)
    assert started is None or started.success, started.message
    assert spin_until(rclpy_node, lambda: any(s.state == 'stopped' for s in statuses), 240.0), \
        [(s.state, s.actions, s.last_reason) for s in statuses]
    return [s for s in statuses if s.state == 'stopped'][-1]


def test_cycle_triggers_the_phoxi_after_every_motion(start_node, ros_env, rclpy_node):
    phoxi = start_phoxi(ros_env, '--trigger')
    driver, cycle = start_cell(start_node, ros_env, capture_retry=2.0,
                               capture_service='/phoxi_camera/trigger_frame',
                               capture_type='phoxi_camera_msgs/srv/TriggerFrame')

    def no_frame_yet():   # the scanner is software-triggered: nothing before the cycle asks
        assert 'published' not in ros_env.log_text(phoxi)
    last = run_cycle(rclpy_node, ros_env, no_frame_yet)
    assert last.actions >= 1, last.last_reason
    # One trigger before the first decision, one after each motion (a lost frame is
    # re-triggered after capture_retry, so at least that many).
    triggers = re.findall(r'^triggered \d+ (\d+)$', ros_env.log_text(phoxi), re.M)
    assert len(triggers) >= last.actions + (1 if 'max_actions' not in last.last_reason else 0)
    # The driver logs its own steps, the cycle each result's message.
    log = ros_env.log_text(driver) + ros_env.log_text(cycle)
    if 'grasp executed' in log:
        # The SmartGrippers were initialised and calibrated first; the jaws are read back
        # (sg_position_symbol), the vacuum cannot be.
        assert 'SmartGrippers initialised and calibrated on T_ROB_L, T_ROB_R' in log
        assert 'jaws read back at' in log or 'vacuum unverified' in log
        # A grasp ends placed at place_pose, released, the arm home (clear of the bin).
        assert 'released, returned home' in log and 'placed at place_pose' in log
    assert 'cycle ended' in ros_env.log_text(cycle)


#: Free-running: the scanner's longest acquisition, as frame_acquisition_time (s).
ACQUISITION = 1.0


def test_free_running_phoxi_frames_count_only_from_an_acquisition_after_the_motion(
        start_node, ros_env, rclpy_node):
    """PhoXi in Freerun (5 Hz, no trigger service): each decision uses a frame the camera
    published at least frame_acquisition_time after the last motion ended, seen from here
    (the driver's results) and not only as the cycle says; fresher frames came between."""
    from action_msgs.msg import GoalStatus, GoalStatusArray
    phoxi = start_phoxi(ros_env, '--rate', '5')
    _, cycle = start_cell(start_node, ros_env, capture_service='',
                          frame_acquisition_time=ACQUISITION)
    ended = {}   # goal id -> ns (ROS time here) its terminal status arrived
    terminal = (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED,
                GoalStatus.STATUS_ABORTED)

    def on_status(msg):
        now = rclpy_node.get_clock().now().nanoseconds
        for s in msg.status_list:
            if s.status in terminal:
                ended.setdefault(bytes(s.goal_info.goal_id.uuid), now)
    for action in ('/execute_push', '/execute_grasp'):
        rclpy_node.create_subscription(GoalStatusArray, f'{action}/_action/status',
                                       on_status, 10)
    last = run_cycle(rclpy_node, ros_env)
    assert last.actions >= 1, last.last_reason
    published = sorted(int(s) for s in re.findall(r'^published \d+ (\d+) ',
                                                  ros_env.log_text(phoxi), re.M))
    used = [(int(s), int(e)) for s, e in re.findall(
        r'scene of the cloud stamped (\d+) ns, \S+ s after the last motion ended \((\d+) ns\)',
        ros_env.log_text(cycle))]
    assert len(used) >= last.actions and len(ended) >= last.actions, (used, ended)
    a_ns, slack = int(ACQUISITION * 1e9), int(0.2e9)
    for stamp, end in used:
        assert stamp in published                      # a frame the camera sent
        assert stamp - end >= a_ns, (stamp, end)       # the cycle's own rule
        # The latest motion the test saw end before the cycle's motion end (the next
        # one cannot start before a scene, ACQUISITION later): the frame is after it.
        before = [t for t in ended.values() if t <= end + a_ns // 2]
        if before:
            assert end >= max(before) - slack and stamp >= max(before) + a_ns - slack
        # Frames newer than the motion but inside the acquisition time were not used.
        assert any(end < p < end + a_ns - slack for p in published), (stamp, end)
    assert sum(1 for t in ended.values() if any(e >= t - slack for _, e in used)) >= \
        last.actions - 1
