<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>stereo_camera</name>
  <version>0.1.0</version>
  <description>Stereo camera source (simulator topics, USB, files), stereo calibration and rectification.</description>
  <maintainer email="ibvs@example.com">Stereo IBVS maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>ibvs_core</depend>
  <depend>ibvs_common</depend>
  <depend>scara_description</depend>
  <depend>rclpy</depend>
  <depend>sensor_msgs</depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
