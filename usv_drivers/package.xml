<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>usv_drivers</name>
  <version>0.1.0</version>
  <description>Hardware drivers (Teensy PWM bridge over MAVLink, Pixhawk IMU, RTK GPS NMEA) and mcap recording and replay.</description>
  <maintainer email="usv@example.com">USV lake-cleaning team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>usv_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-pymavlink</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>  <!-- mcap chunks (zstd), reader and writer -->
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-yaml</exec_depend>  <!-- rosbag2 metadata, offered QoS profiles -->
  <exec_depend>python3-matplotlib</exec_depend>  <!-- evaluate: plots -->
  <exec_depend>usv_planner</exec_depend>  <!-- evaluate: swept fraction (planner API) -->
  <exec_depend>usv_control</exec_depend>  <!-- evaluate: cross-track error (path projection) -->

  <exec_depend>ros2launch</exec_depend>  <!-- launch/*.launch.py (apt Jazzy) -->
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
