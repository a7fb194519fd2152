<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kite_control</name>
  <version>0.1.0</version>
  <description>The runtime nodes: estimator, phase controller, MAVLink bridge, operator console and recorder.</description>
  <maintainer email="winch-team@kite-winch.example.org">Kite winch team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>kite_interfaces</exec_depend>
  <exec_depend>kite_common</exec_depend>
  <exec_depend>kite_model</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pymavlink</exec_depend>
  <exec_depend>mcap</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
