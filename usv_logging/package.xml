<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>usv_logging</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible mcap recording, replay and recovery of lake runs (profile ros2, ros2msg schemas, cdr messages).</description>
  <maintainer email="usv@example.com">USV lake-cleaning team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>usv_common</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>  <!-- mcap chunks (zstd), reader and writer -->
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-yaml</exec_depend>  <!-- rosbag2 metadata, offered QoS profiles -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
