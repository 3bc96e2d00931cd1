<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>doc_planner</name>
  <version>0.1.0</version>
  <description>DOC swarm macroscopic planner: finite-volume PDE, cost terms, direct and indirect DOC, track coverage P_s, static goals, and the planner node.</description>
  <maintainer email="maintainers@doc-swarm.dev">DOC swarm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>doc_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
