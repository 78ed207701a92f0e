<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ibvs_experiments</name>
  <version>0.1.0</version>
  <description>Experiment runners of the stereo IBVS pipeline: simulated pick and place, Table 1, fault suite, safety trials.</description>
  <maintainer email="ibvs@example.com">Stereo IBVS maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>ibvs_core</depend>
  <depend>ibvs_common</depend>
  <depend>ibvs_bringup</depend>
  <depend>ibvs_tools</depend>
  <depend>rclpy</depend>
  <depend>scara_description</depend>
  <exec_depend>stereo_camera</exec_depend>
  <exec_depend>feature_tracker</exec_depend>
  <exec_depend>target_predictor</exec_depend>
  <exec_depend>ibvs_controller</exec_depend>
  <exec_depend>scara_driver_sim</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
