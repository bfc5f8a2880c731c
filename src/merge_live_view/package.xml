<?xml version="1.0"?>
<package format="3">
  <name>merge_live_view</name>
  <version>0.1.0</version>
  <description>Serves the running merge graph to Foxglove over its WebSocket protocol: every topic as raw CDR with its
    ros2msg schema, the scene (ego, highway cars, route, merge point, plans) as Foxglove scene entities.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <!-- pip only (no rosdep key; requirements.txt pins it): foxglove-sdk -->
  <export><build_type>ament_python</build_type></export>
</package>
