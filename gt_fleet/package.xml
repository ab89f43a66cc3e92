<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gt_fleet</name>
  <version>0.1.0</version>
  <description>Fleet nodes of gt-fdi: a simulator of many turbines publishing one measurement
    array per site per sample, and a per-site FDI node running the batched residual generator,
    detector and isolator over every turbine of its site, with an operator status.</description>
  <maintainer email="gt-fdi@users.noreply.github.com">gt-fdi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>gt_fdi_msgs</exec_depend>
  <exec_depend>gt_fdi_ros</exec_depend>
  <exec_depend>fdi_residual_node</exec_depend>
  <exec_depend>fdi_classifier_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
