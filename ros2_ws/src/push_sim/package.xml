<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>push_sim</name>
  <version>0.1.0</version>
  <description>The simulated world: pybullet bin world, heaps, objects, the simulated PhoXi camera, SimCell, grasp physics (jaws, suction seal) and scene recordings. No rclpy.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>push_core</exec_depend>
  <exec_depend>yumi_motion</exec_depend>
  <exec_depend>grasp_quality</exec_depend>
  <exec_depend>push_perception</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- pip keys of rosdep/python.yaml -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-trimesh-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
