cmake_minimum_required(VERSION 3.16)
project(kite_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Every message and service of DESIGN.md section 3; units and signs are in each file's comments.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WinchSensors.msg"
  "msg/WinchCommand.msg"
  "msg/WinchState.msg"
  "msg/CycleStats.msg"
  "msg/ControllerStatus.msg"
  "msg/GliderState.msg"
  "msg/PitchSetpoint.msg"
  "msg/LinkStatus.msg"
  "msg/HwEncoder.msg"
  "msg/HwAnalog.msg"
  "msg/HwServo.msg"
  "msg/SimTruth.msg"
  "msg/OperatorCommand.msg"
  "srv/SetMode.srv"
  "srv/EStop.srv"
  "srv/ReleaseCable.srv"
  "srv/SimFault.srv"
  "srv/SetCableLength.srv"
  "srv/Jog.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
