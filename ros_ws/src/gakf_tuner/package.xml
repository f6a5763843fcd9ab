<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gakf_tuner</name>
  <version>0.1.0</version>
  <description>KF-RBFNN online gain adapter for the eq. 17 controller, its Lévy-flight genetic algorithm, the YAML artifact and the tuner node.</description>
  <maintainer email="maintainers@example.com">GA-KF-RBFNN formation maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>omni_robot</exec_depend>
  <exec_depend>formation_broadcast</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
