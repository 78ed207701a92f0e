<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>scara_description</name>
  <version>0.1.0</version>
  <description>Shared models of the stereo IBVS product: SCARA geometry, kinematics and URDF, pinhole camera, stereo rig, triangulation.</description>
  <maintainer email="ibvs@example.com">Stereo IBVS maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>ibvs_core</depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
