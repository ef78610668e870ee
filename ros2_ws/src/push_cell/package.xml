<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>push_cell</name>
  <version>0.1.0</version>
  <description>The cell cycle: grasp when a grasp is good, push when it pays (the paper's threshold rule or its two-step value), until the bin is clear.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>push_interfaces</exec_depend>
  <exec_depend>push_core</exec_depend>
  <exec_depend>push_ros</exec_depend>
  <exec_depend>push_perception</exec_depend>
  <exec_depend>grasp_quality</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>builtin_interfaces</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
