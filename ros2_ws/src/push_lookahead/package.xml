<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>push_lookahead</name>
  <version>0.1.0</version>
  <description>Push policies that predict a push before choosing it: a pybullet forward model of a linear push and the sim_lookahead and quality_lookahead policies, served by planner_node as plugins.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Keys: ROS packages, and rosdep keys of ros/rosdistro rosdep/python.yaml. -->
  <exec_depend>push_core</exec_depend>
  <!-- A plugin of push_planner's policy registry (entry points in setup.py). -->
  <exec_depend>push_planner</exec_depend>
  <exec_depend>grasp_quality</exec_depend>
  <exec_depend>push_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- trimesh and pybullet have only pip keys in rosdep/python.yaml. -->
  <exec_depend>python3-trimesh-pip</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
