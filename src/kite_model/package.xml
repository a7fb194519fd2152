<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kite_model</name>
  <version>0.1.0</version>
  <description>The winch and its hardware as plain Python (no rclpy): winch parameters, Phidget and R/C pulse conversions, the message contract's constants.</description>
  <maintainer email="winch-team@kite-winch.example.org">Kite winch team</maintainer>
  <license>Apache-2.0</license>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
