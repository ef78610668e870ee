<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>push_perception</name>
  <version>0.1.0</version>
  <description>Depth cloud to segmented objects: PointCloud2 parsing, bin crop, floor and wall removal, Euclidean clustering; segmentation and rosbag2 replay nodes.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>push_interfaces</exec_depend>
  <exec_depend>push_core</exec_depend>
  <exec_depend>push_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- rosbags (bag.py, record_synthetic_scenes): rosdep's pip key -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- open3d (test_clustering's check against its DBSCAN) has no rosdep key:
       pip: open3d (requirements-cell.txt) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
