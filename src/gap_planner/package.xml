<?xml version="1.0"?>
<package format="3">
  <name>gap_planner</name>
  <version>0.1.0</version>
  <description>A second speed planner (IDM-style gap follower) that answers the ST planner's interface contract.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>sumo_bridge</exec_depend>
  <exec_depend>st_planner</exec_depend>
  <exec_depend>ddpg_policy</exec_depend>
  <exec_depend>merge_supervisor</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
