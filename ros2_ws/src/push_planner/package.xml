<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>push_planner</name>
  <version>0.1.0</version>
  <description>The five linear push policies of Danielczuk et al. (CASE 2018), collision-free push checking, and the planner node serving /plan_push.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Keys: ROS packages, and rosdep keys of ros/rosdistro rosdep/{base,python}.yaml. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>push_interfaces</exec_depend>
  <exec_depend>push_core</exec_depend>
  <exec_depend>push_ros</exec_depend>
  <!-- push_perception.conversions: the object point clouds of ObjectCluster messages. -->
  <exec_depend>push_perception</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <!-- python-fcl (import fcl): pip key of rosdep/python.yaml, needs libfcl-dev. -->
  <exec_depend>python-fcl-pip</exec_depend>
  <!-- Policies of other packages (push_lookahead's sim_lookahead...) are plugins found
       by entry point when installed; this package depends on none of them. -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-trimesh-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
