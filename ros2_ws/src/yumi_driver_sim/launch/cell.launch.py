"""The real cell: driver_node (mode real) + segmentation on the PhoXi cloud + planner.

Start the drivers first (README.md of this package, "On the robot cell"): the PhoXi
ROS 2 driver (lifecycle configure, activate) and abb_ros2's YuMi bring-up with its
joint_trajectory_controller active and EGM running. Then:

    ros2 launch yumi_driver_sim cell.launch.py \\
        sensor_to_bin:='[x, y, z, qx, qy, qz, qw]' dry_run:=true

``dry_run`` defaults to true: pushes are planned, checked and logged, and nothing is
sent to the robot until it is set to false. The PhoXi driver's cloud topic is
remapped onto the graph's ``/camera/points``; the driver talks to abb_ros2's
``/joint_trajectory_controller/joint_trajectory`` (or its ``follow_joint_trajectory``
action with ``use_action:=true``) and follows ``/joint_states``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

#: abb_ros2 YuMi (PR #86): robl_joint_1..7, robr_joint_1..7 in the ros2_control order.
YUMI_JOINTS = '[' + ', '.join(f'rob{side}_joint_{n}' for side in 'lr'
                              for n in range(1, 8)) + ']'


def config(pkg, name):
    """[path] of a package's config YAML, or [] if that package ships none."""
    path = os.path.join(get_package_share_directory(pkg), 'config', name)
    return [path] if os.path.exists(path) else []


def arg(name, default, description=''):
    return DeclareLaunchArgument(name, default_value=default, description=description)


def generate_launch_description():
    args = [
        arg('points_topic', '/phoxi_camera/points',
            'PointCloud2 topic of the PhoXi ROS 2 driver (check with ros2 topic list)'),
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
        arg('policy', 'boundary_shear'),
    ]
    value = LaunchConfiguration
    driver = Node(
        package='yumi_driver_sim', executable='driver_node', name='driver_node',
        output='screen',
        parameters=config('yumi_driver_sim', 'cell.yaml') + [{
            'mode': 'real',
            'dry_run': ParameterValue(value('dry_run'), value_type=bool),
            'trajectory_topic': ParameterValue(value('trajectory_topic'), value_type=str),
            'joint_states_topic': ParameterValue(value('joint_states_topic'), value_type=str),
            'joint_prefix': ParameterValue(value('joint_prefix'), value_type=str),
            # A plain substitution is read as YAML: '[a, b]' becomes a string array.
            'controller_joints': value('controller_joints'),
            'use_action': ParameterValue(value('use_action'), value_type=bool),
            'goal_tolerance': ParameterValue(value('goal_tolerance'), value_type=float),
            'path_tolerance': ParameterValue(value('path_tolerance'), value_type=float),
            'goal_time_slack': ParameterValue(value('goal_time_slack'), value_type=float),
        }])
    segmentation = Node(
        package='push_perception', executable='segmentation_node', name='segmentation_node',
        output='screen', parameters=config('push_perception', 'segmentation.yaml') + [{
            'sensor_frame': ParameterValue(value('sensor_frame'), value_type=str),
            'sensor_to_bin': value('sensor_to_bin'),
        }],
        remappings=[('/camera/points', LaunchConfiguration('points_topic'))])
    grasp = Node(
        package='grasp_quality', executable='grasp_quality_node', name='grasp_quality_node',
        output='screen', parameters=config('grasp_quality', 'grasp_quality.yaml'))
    planner = Node(
        package='push_planner', executable='planner_node', name='planner_node',
        output='screen', parameters=config('push_planner', 'planner.yaml') + [
            {'policy': LaunchConfiguration('policy')}])
    return LaunchDescription(args + [driver, segmentation, grasp, planner])
