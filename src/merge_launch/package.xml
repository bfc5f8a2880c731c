<?xml version="1.0"?>
<package format="3">
  <name>merge_launch</name>
  <version>0.1.0</version>
  <description>The merge graph's launcher: the graph description (config/graph.yaml, schema-validated), the
    process supervisor, and its actions (recording, fault injection, relays); merge_run, merge_faults,
    merge_check (replay check mode with the nodes started from the description), soak and graph benchmarks.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>merge_recorder</exec_depend>
  <exec_depend>sumo_bridge</exec_depend>
  <exec_depend>gap_planner</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
