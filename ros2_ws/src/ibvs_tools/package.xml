<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ibvs_tools</name>
  <version>0.1.0</version>
  <description>Lab tools of the stereo IBVS pipeline: topic inspector, MCAP recorder and bag tool, image fault injector.</description>
  <maintainer email="ibvs@example.com">Stereo IBVS maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>ibvs_core</depend>
  <depend>ibvs_common</depend>
  <depend>scara_description</depend>
  <depend>rclpy</depend>
  <depend>sensor_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>std_srvs</depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
