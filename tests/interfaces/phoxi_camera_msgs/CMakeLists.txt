# TEST-ONLY stand-in of the real phoxi_camera_msgs (see tests/interfaces/README.md): never installed
# on the cell, built only by scripts/build_test_interfaces.sh.
cmake_minimum_required(VERSION 3.8)
project(phoxi_camera_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "srv/TriggerFrame.srv"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
