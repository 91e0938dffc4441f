<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>usv_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the lake-cleaning USV: the node graph of a run, launch files for the simulation and the boat, the simulated-mission runner, offline evaluation of recorded runs, and the parameter files.</description>
  <maintainer email="usv@example.com">USV lake-cleaning team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>usv_common</exec_depend>
  <exec_depend>usv_msgs</exec_depend>
  <exec_depend>usv_planner</exec_depend>
  <exec_depend>usv_control</exec_depend>
  <exec_depend>usv_estimation</exec_depend>
  <exec_depend>usv_drivers</exec_depend>
  <exec_depend>usv_logging</exec_depend>
  <exec_depend>usv_sim</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>  <!-- sortie_runner: battery/recharge -->
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-shapely</exec_depend>  <!-- operator_core: swept area, transits -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>  <!-- rosdep python.yaml (pip) -->
  <exec_depend>ros2launch</exec_depend>  <!-- launch/*.launch.py (apt Jazzy) -->
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-selenium</test_depend>  <!-- the operator page's browser test -->
  <test_depend>chromedriver</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
