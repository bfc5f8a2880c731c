<?xml version="1.0"?>
<package format="3">
  <name>sumo_bridge</name>
  <version>0.1.0</version>
  <description>SUMO (libsumo) simulation of the on-ramp merge, its gymnasium environment, the bridge node and the fault relay.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
