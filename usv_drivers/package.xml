<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>usv_drivers</name>
  <version>0.1.0</version>
  <description>Hardware drivers of the lake-cleaning USV: the Teensy PWM bridge over MAVLink, the Pixhawk IMU, the RTK GPS (NMEA), and a stand-in for the Teensy firmware.</description>
  <maintainer email="usv@example.com">USV lake-cleaning team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>usv_common</exec_depend>
  <exec_depend>usv_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-pymavlink-pip</exec_depend>
  <exec_depend>python3-pynmea2</exec_depend>  <!-- rosdep python.yaml; apt python3-nmea2 -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
