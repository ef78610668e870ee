<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>push_experiment</name>
  <version>0.1.0</version>
  <description>The simulation study of Danielczuk et al. (CASE 2018), reproduced and extended: Algorithm 1 heaps, rollouts of every policy, statistics, figures, closed-loop clearing and policy comparisons.</description>
  <maintainer email="maintainers@push-policies.org">Push policies maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Keys: ROS packages, and rosdep keys of ros/rosdistro rosdep/python.yaml. -->
  <exec_depend>push_core</exec_depend>
  <exec_depend>push_cell</exec_depend>
  <exec_depend>push_perception</exec_depend>
  <exec_depend>push_planner</exec_depend>
  <exec_depend>push_lookahead</exec_depend>
  <exec_depend>grasp_quality</exec_depend>
  <exec_depend>push_sim</exec_depend>
  <exec_depend>yumi_motion</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- No rosdep key in rosdep/python.yaml, install with pip:
       pip: statsmodels (analysis: RM-ANOVA; requirements-cell.txt),
       optional pip: ray (only to run heaps on a ray cluster; checked at run time). -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-trimesh-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
