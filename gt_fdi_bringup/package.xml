<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gt_fdi_bringup</name>
  <version>0.1.0</version>
  <description>Starts the gt-fdi graph: launch file, the graph parameter file and a
    one-process executable running simulator, residual and classifier nodes in one
    executor.</description>
  <maintainer email="gt-fdi@users.noreply.github.com">gt-fdi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>gt_fdi_ros</exec_depend>
  <exec_depend>gt_sim_node</exec_depend>
  <exec_depend>fdi_residual_node</exec_depend>
  <exec_depend>fdi_classifier_node</exec_depend>
  <exec_depend>gt_fleet</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
