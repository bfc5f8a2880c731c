<?xml version="1.0"?>
<package format="3">
  <name>merge_offline</name>
  <version>0.1.0</version>
  <description>Offline tools on the simulator: in-process evaluation (local processes or Ray), the agents it runs, DDPG training.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>sumo_bridge</exec_depend>
  <exec_depend>st_planner</exec_depend>
  <exec_depend>ddpg_policy</exec_depend>
  <exec_depend>merge_supervisor</exec_depend>
  <exec_depend>gap_planner</exec_depend>
  <exec_depend>merge_launch</exec_depend>
  <exec_depend>merge_live_view</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
