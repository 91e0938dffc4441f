<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>usv_common</name>
  <version>0.1.0</version>
  <description>Facts every node of the lake-cleaning USV shares (topic names, frames, WGS84 to map geodesy, GNSS fix semantics, the vehicle model, the mission-file header reader) and the rclpy helpers of the nodes (typed parameters, QoS, the node main loop, diagnostics).</description>
  <maintainer email="usv@example.com">USV lake-cleaning team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pymap3d</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
