<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>yumi_driver_sim</name>
  <version>0.1.0</version>
  <description>The YuMi driver node: sim (executed in push_sim's world) or real against abb_ros2's YuMi joint_trajectory_controller with success only on arrival; trajectories, tracking, the sim and real executors.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>push_interfaces</exec_depend>
  <exec_depend>push_perception</exec_depend>
  <exec_depend>push_core</exec_depend>
  <exec_depend>push_ros</exec_depend>
  <exec_depend>push_sim</exec_depend>
  <exec_depend>yumi_motion</exec_depend>
  <exec_depend>grasp_quality</exec_depend>
  <!-- Only for use_action:=true (FollowJointTrajectory); imported lazily. -->
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip keys of rosdep/python.yaml -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-trimesh-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
