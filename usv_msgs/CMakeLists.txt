cmake_minimum_required(VERSION 3.8)
project(usv_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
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
  "srv/PlanMission.srv"
  DEPENDENCIES std_msgs geometry_msgs nav_msgs
)

# Pure-Python facts shared by every node (no rclpy in usv_common itself; usv_common.ros holds
# the rclpy helpers that only nodes import).
ament_python_install_package(usv_common)

# The parameter files and bundled missions live at the top of the repository (one place);
# installed here so that launch files on the boat find them (usv_common.stack.config_dir).
install(DIRECTORY ../config/ DESTINATION share/${PROJECT_NAME}/config)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
