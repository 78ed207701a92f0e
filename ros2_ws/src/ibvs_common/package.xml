<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ibvs_common</name>
  <version>0.1.0</version>
  <description>ROS environment (LOCALHOST discovery, domain id, Fast DDS profile), node runner, parameter and diagnostics helpers shared by every node.</description>
  <maintainer email="ibvs@example.com">Stereo IBVS maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>rcl_interfaces</depend>
  <depend>builtin_interfaces</depend>
  <depend>diagnostic_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>ibvs_core</depend>
  <depend>scara_description</depend>

  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
