cmake_minimum_required(VERSION 3.16)
project(gt_fdi_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GasTurbineMeasurement.msg"
  "msg/FaultTruth.msg"
  "msg/Residuals.msg"
  "msg/FaultIsolation.msg"
  "msg/GasTurbineMeasurementArray.msg"
  "msg/FaultTruthArray.msg"
  "msg/ResidualsArray.msg"
  "msg/FaultIsolationArray.msg"
  "msg/FleetStatus.msg"
  DEPENDENCIES std_msgs
)

if(BUILD_TESTING)
  # lint of the definitions: every field documented, float fields with [units]
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_msg_definitions test/test_msg_definitions.py)
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
