<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kite_tools</name>
  <version>0.1.0</version>
  <description>The kite command line: bring-up of a profile (kite up), the headless batch runner (kite sim), replay, report and identify. Not needed on the winch computer's control path.</description>
  <maintainer email="winch-team@kite-winch.example.org">Kite winch team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>kite_interfaces</exec_depend>
  <exec_depend>kite_common</exec_depend>
  <exec_depend>kite_model</exec_depend>
  <exec_depend>kite_control</exec_depend>
  <exec_depend>kite_sim</exec_depend>
  <exec_depend>kite_winch_driver</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
