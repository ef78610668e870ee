# TEST-ONLY stand-in of the real abb_rapid_sm_addin_msgs (see tests/interfaces/README.md): never installed
# on the cell, built only by scripts/build_test_interfaces.sh.
cmake_minimum_required(VERSION 3.8)
project(abb_rapid_sm_addin_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RuntimeState.msg"
  "msg/StateMachineState.msg"
  "srv/SetSGCommand.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
