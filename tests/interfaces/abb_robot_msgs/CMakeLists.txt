# TEST-ONLY stand-in of the real abb_robot_msgs (see tests/interfaces/README.md): never installed
# on the cell, built only by scripts/build_test_interfaces.sh.
cmake_minimum_required(VERSION 3.8)
project(abb_robot_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SystemState.msg"
  "msg/MechanicalUnitState.msg"
  "msg/RAPIDTaskState.msg"
  "msg/RAPIDSymbolPath.msg"
  "srv/TriggerWithResultCode.srv"
  "srv/GetRAPIDNum.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
