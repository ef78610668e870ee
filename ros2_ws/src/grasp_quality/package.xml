<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_quality</name>
  <version>0.1.0</version>
  <description>Robust analytic parallel-jaw (Dex-Net 2.0 style) and suction (Dex-Net 3.0 style) grasp quality, the push metrics, and the grasp quality node.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>push_interfaces</exec_depend>
  <exec_depend>push_core</exec_depend>
  <exec_depend>push_ros</exec_depend>
  <exec_depend>push_perception</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- pip keys of rosdep/python.yaml: python-fcl (import fcl) needs libfcl-dev. -->
  <exec_depend>python-fcl-pip</exec_depend>
  <exec_depend>python3-trimesh-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
