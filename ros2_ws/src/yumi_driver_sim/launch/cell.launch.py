"""The real cell: our nodes, the cell cycle and, behind arguments, the drivers' bring-up.

Always started: driver_node (mode real), segmentation_node on the PhoXi cloud,
grasp_quality_node, planner_node and cell_cycle_node (call ``/cell_cycle/start``).
Behind arguments (their packages from cell.repos; README.md of this package, "On the robot
cell"):

- ``start_phoxi:=true``: the PhoXi ROS 2 driver as a lifecycle node ``phoxi_camera`` (no
  namespace: its relative ``points`` is ``/points``), configured, then activated, in
  ``trigger_mode`` (default Software: the cycle calls ``/phoxi_camera/trigger_frame``);
- ``start_robot:=true``: abb_ros2's ``abb_control.launch.py`` for the YuMi with the
  controllers file this package ships (``config/yumi_controllers.yaml``);
- ``start_rws_client:=true``: abb_ros2's ``abb_rws_client.launch.py`` (the controller
  state driver_node waits for, the SmartGripper services).

    ros2 launch yumi_driver_sim cell.launch.py start_phoxi:=true phoxi_device_id:=<ID> \\
        start_robot:=true start_rws_client:=true rws_ip:=<IP> \\
        sensor_to_bin:='[x, y, z, qx, qy, qz, qw]' dry_run:=true

``dry_run`` defaults to true: motions are planned, checked and logged, nothing is sent.
"""

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, IncludeLaunchDescription,
                            RegisterEventHandler)
from launch.conditions import IfCondition
from launch.events import matches_action
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare
from lifecycle_msgs.msg import Transition
from yumi_driver_sim.cell_config import cell_reach, config

#: abb_ros2 YuMi (PR #86): robl_joint_1..7, robr_joint_1..7 in the ros2_control order.
YUMI_JOINTS = '[' + ', '.join(f'rob{side}_joint_{n}' for side in 'lr'
                              for n in range(1, 8)) + ']'
#: The PhoXi driver's node name (its launch file's camera_name default) and the topic its
#: relative publisher name resolves to when it runs in no namespace, as started here.
PHOXI_NODE = 'phoxi_camera'
PHOXI_POINTS = '/points'


def arg(name, default, description=''):
    return DeclareLaunchArgument(name, default_value=default, description=description)


def typed(name, kind):
    return ParameterValue(LaunchConfiguration(name), value_type=kind)


ARGS = [
    arg('points_topic', PHOXI_POINTS,
        "the PhoXi driver's cloud: its relative 'points' in no namespace"),
    arg('sensor_frame', 'phoxi_camera_sensor', "the PhoXi driver's frame_id"),
    arg('sensor_to_bin', '[0.0, 0.0, 0.80, 1.0, 0.0, 0.0, 0.0]',
        'calibrated pose of the sensor frame in the bin frame [x,y,z,qx,qy,qz,qw]'),
    DeclareLaunchArgument('dry_run', default_value='true'),
    arg('trajectory_topic', '/joint_trajectory_controller/joint_trajectory'),
    arg('joint_states_topic', '/joint_states'),
    arg('joint_prefix', ''),
    arg('controller_joints', YUMI_JOINTS, "the controller's joints, in its order"),
    arg('use_action', 'false', 'send FollowJointTrajectory goals (needs control_msgs)'),
    arg('goal_tolerance', '0.01'),
    arg('path_tolerance', '0.2'),
    arg('goal_time_slack', '1.0'),
    arg('robot_state_check', 'true', 'move only when RWS says motors on, AUTO, RAPID, EGM'),
    arg('gripper', 'rws_smart_gripper', "'none' or 'rws_smart_gripper'"),
    arg('speed_override', '1.0', 'fraction of every joint speed, (0, 1]; also at run time'),
    arg('policy', 'boundary_shear'),
    arg('capture_service', f'/{PHOXI_NODE}/trigger_frame',
        "called after every motion ('' with trigger_mode Freerun)"),
    arg('capture_type', 'phoxi_camera_msgs/srv/TriggerFrame'),
    arg('frame_acquisition_time', '0.0', 'Freerun: the longest acquisition, s'),
    arg('start_phoxi', 'false', 'start and activate the PhoXi ROS 2 driver'),
    arg('phoxi_device_id', '', "the scanner's serial or network ID"),
    arg('phoxi_trigger_mode', 'Software', "'Software' or 'Freerun'"),
    arg('start_robot', 'false', "start abb_ros2's abb_control.launch.py for the YuMi"),
    arg('description_package', 'abb_irb14000_support', 'the YuMi description (PR #86)'),
    arg('description_file', 'irb14000.urdf.xacro'),
    arg('start_rws_client', 'false', "start abb_ros2's RWS client"),
    arg('rws_ip', 'None', "the robot controller's IP address"),
]


def our_nodes():
    value = LaunchConfiguration
    driver = Node(
        package='yumi_driver_sim', executable='driver_node', name='driver_node',
        output='screen',
        parameters=config('yumi_driver_sim', 'cell.yaml') + [{
            'mode': 'real',
            'dry_run': typed('dry_run', bool),
            'trajectory_topic': typed('trajectory_topic', str),
            'joint_states_topic': typed('joint_states_topic', str),
            'joint_prefix': typed('joint_prefix', str),
            # A plain substitution is read as YAML: '[a, b]' becomes a string array.
            'controller_joints': value('controller_joints'),
            'use_action': typed('use_action', bool),
            'goal_tolerance': typed('goal_tolerance', float),
            'path_tolerance': typed('path_tolerance', float),
            'goal_time_slack': typed('goal_time_slack', float),
            'robot_state_check': typed('robot_state_check', bool),
            'gripper': typed('gripper', str),
            'speed_override': typed('speed_override', float),
        }])
    segmentation = Node(
        package='push_perception', executable='segmentation_node', name='segmentation_node',
        output='screen', parameters=config('push_perception', 'segmentation.yaml') + [{
            'sensor_frame': typed('sensor_frame', str),
            'sensor_to_bin': value('sensor_to_bin'),
        }],
        remappings=[('/camera/points', LaunchConfiguration('points_topic'))])
    grasp = Node(
        package='grasp_quality', executable='grasp_quality_node', name='grasp_quality_node',
        output='screen',
        parameters=config('grasp_quality', 'grasp_quality.yaml') + cell_reach())
    planner = Node(
        package='push_planner', executable='planner_node', name='planner_node',
        output='screen', parameters=config('push_planner', 'planner.yaml') + [
            {'policy': LaunchConfiguration('policy')}])
    cycle = Node(
        package='push_cell', executable='cell_cycle_node', name='cell_cycle_node',
        output='screen', parameters=config('push_cell', 'cell_cycle.yaml') + [{
            'policy': LaunchConfiguration('policy'),
            'capture_service': typed('capture_service', str),
            'capture_type': typed('capture_type', str),
            'frame_acquisition_time': typed('frame_acquisition_time', float),
            'autostart': False,
        }])
    return [driver, segmentation, grasp, planner, cycle]


def phoxi_bringup():
    """The PhoXi driver as a lifecycle node, configured at start, activated once inactive."""
    when = IfCondition(LaunchConfiguration('start_phoxi'))
    phoxi = LifecycleNode(
        package='phoxi_camera', executable='phoxi_camera_node', name=PHOXI_NODE,
        namespace='', output='screen', condition=when,
        parameters=[PathJoinSubstitution([FindPackageShare('phoxi_camera'), 'config',
                                          'phoxi_camera.yaml']),
                    {'device_id': typed('phoxi_device_id', str),
                     'trigger_mode': typed('phoxi_trigger_mode', str)}])
    configure = EmitEvent(condition=when, event=ChangeState(
        lifecycle_node_matcher=matches_action(phoxi),
        transition_id=Transition.TRANSITION_CONFIGURE))
    activate = RegisterEventHandler(condition=when, event_handler=OnStateTransition(
        target_lifecycle_node=phoxi, goal_state='inactive',
        entities=[EmitEvent(event=ChangeState(
            lifecycle_node_matcher=matches_action(phoxi),
            transition_id=Transition.TRANSITION_ACTIVATE))]))
    return [phoxi, activate, configure]


def robot_bringup():
    """abb_ros2's YuMi control (our controllers file) and its RWS client."""
    abb = PathJoinSubstitution([FindPackageShare('abb_bringup'), 'launch'])
    control = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(PathJoinSubstitution([abb, 'abb_control.launch.py'])),
        condition=IfCondition(LaunchConfiguration('start_robot')),
        launch_arguments={
            'description_package': LaunchConfiguration('description_package'),
            'description_file': LaunchConfiguration('description_file'),
            'runtime_config_package': 'yumi_driver_sim',
            'controllers_file': 'yumi_controllers.yaml',
            'use_fake_hardware': 'false',
            'rws_ip': LaunchConfiguration('rws_ip'),
            'launch_rviz': 'false',
        }.items())
    rws = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(PathJoinSubstitution([abb, 'abb_rws_client.launch.py'])),
        condition=IfCondition(LaunchConfiguration('start_rws_client')),
        launch_arguments={'robot_ip': LaunchConfiguration('rws_ip')}.items())
    return [control, rws]


def generate_launch_description():
    return LaunchDescription(ARGS + phoxi_bringup() + robot_bringup() + our_nodes())
