cmake_minimum_required(VERSION 3.8)
project(rotor_dynamics_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ToolSegment.msg"
  "msg/ToolChange.msg"
  "msg/ToolTipFrf.msg"
  "msg/StabilityLobes.msg"
  "msg/CuttingRecommendation.msg"
  "msg/VibrationSignal.msg"
  "msg/ChatterEvent.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
