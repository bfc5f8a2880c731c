<?xml version="1.0"?>
<package format="3">
  <name>merge_recorder</name>
  <version>0.1.0</version>
  <description>Records every topic of the merge graph into MCAP (raw CDR, ros2msg schemas, run metadata) and publishes
    Foxglove scene markers; the shared MCAP reading code of scripts/replay.py, recording_metrics.py, repair_mcap.py.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip only (no rosdep key; requirements.txt pins them): mcap, mcap-ros2-support -->
  <export><build_type>ament_python</build_type></export>
</package>
