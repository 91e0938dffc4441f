cmake_minimum_required(VERSION 3.8)
project(usv_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ThrusterCommand.msg"
  "msg/ThrusterPwm.msg"
  "msg/CoverageCell.msg"
  "msg/PathSegment.msg"
  "msg/CoveragePlan.msg"
  "msg/FollowerStatus.msg"
  "msg/Obstacle.msg"
  "msg/ObstacleArray.msg"
  "srv/PlanMission.srv"
  "srv/FollowerCommand.srv"
  DEPENDENCIES std_msgs geometry_msgs nav_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
