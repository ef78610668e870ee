cmake_minimum_required(VERSION 3.8)
project(push_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ObjectCluster.msg"
  "msg/SegmentedScene.msg"
  "msg/PushAction.msg"
  "msg/Grasp.msg"
  "msg/CycleStatus.msg"
  "msg/FrameRejection.msg"
  "srv/PlanPush.srv"
  "srv/EvaluateGrasps.srv"
  "action/ExecutePush.action"
  "action/ExecuteGrasp.action"
  DEPENDENCIES std_msgs geometry_msgs sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
