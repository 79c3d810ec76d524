# ROS 2 package with the telemand link's message types. Not part of the telemand build: copy this
# folder into a ROS 2 workspace's src/ and run colcon build (docs/link.md).
cmake_minimum_required(VERSION 3.8)
project(telemand_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TeleopCommand.msg"
  "msg/AvatarFeedback.msg"
  "msg/LinkStatus.msg")
ament_export_dependencies(rosidl_default_runtime)
ament_package()
