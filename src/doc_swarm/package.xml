<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>doc_swarm</name>
  <version>0.1.0</version>
  <description>DOC swarm bringup and tooling: the doc-swarm launcher (run, agents, plan, score, compare, generate, topics), the node-graph description and launch file, the monitor node, scoring and the track Monte Carlo, plots and the MCAP recorder.</description>
  <maintainer email="maintainers@doc-swarm.dev">DOC swarm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>doc_msgs_py</exec_depend>
  <exec_depend>doc_planner</exec_depend>
  <exec_depend>doc_agents</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
