<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>yumi_motion</name>
  <version>0.1.0</version>
  <description>The YuMi model both the simulated and the real arm execute: kinematics (pybullet IK on the generated URDF), the cell layout, grasp requests, push and grasp motion plans. No rclpy.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>push_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip key of rosdep/python.yaml -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
