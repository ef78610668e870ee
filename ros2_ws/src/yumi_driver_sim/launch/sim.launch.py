"""The simulated cell: driver_node (mode sim) + segmentation, grasp quality, planner.

    ros2 launch yumi_driver_sim sim.launch.py heap_seed:=3 publish_rate:=1.0

Each node reads its package's YAML from share/<pkg>/config.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from yumi_driver_sim.cell_config import cell_reach, config


def generate_launch_description():
    args = [
        DeclareLaunchArgument('heap_seed', default_value='1'),
        DeclareLaunchArgument('n_objects', default_value='10'),
        DeclareLaunchArgument('publish_rate', default_value='0.0',
                              description='Hz; 0 publishes on /capture, load and push only'),
        DeclareLaunchArgument('policy', default_value='boundary_shear'),
    ]
    driver = Node(
        package='yumi_driver_sim', executable='driver_node', name='driver_node',
        output='screen',
        parameters=config('yumi_driver_sim', 'cell.yaml') + [{
            'mode': 'sim',
            'heap_seed': ParameterValue(LaunchConfiguration('heap_seed'), value_type=int),
            'n_objects': ParameterValue(LaunchConfiguration('n_objects'), value_type=int),
            'publish_rate': ParameterValue(LaunchConfiguration('publish_rate'),
                                           value_type=float),
        }])
    segmentation = Node(
        package='push_perception', executable='segmentation_node', name='segmentation_node',
        output='screen', parameters=config('push_perception', 'segmentation.yaml'))
    grasp = Node(
        package='grasp_quality', executable='grasp_quality_node', name='grasp_quality_node',
        output='screen',
        parameters=config('grasp_quality', 'grasp_quality.yaml') + cell_reach())
    planner = Node(
        package='push_planner', executable='planner_node', name='planner_node',
        output='screen', parameters=config('push_planner', 'planner.yaml') + [
            {'policy': LaunchConfiguration('policy')}])
    return LaunchDescription(args + [driver, segmentation, grasp, planner])
