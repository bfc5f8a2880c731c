<?xml version="1.0"?>
<package format="3">
  <name>merge_report</name>
  <version>0.1.0</version>
  <description>A run report in one HTML file (PNG figures embedded): per episode the S-T diagram with the ST and RL
    plans and the predicted obstacles at chosen ticks, speed / acceleration / jerk, the rule of Algorithm 1 at each
    tick, outcome and metrics; a summary across episodes; the same summary plots for evaluate --json results.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>merge_recorder</exec_depend>
  <exec_depend>merge_offline</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <!-- pip only (no rosdep key; requirements.txt pins it): matplotlib -->
  <export><build_type>ament_python</build_type></export>
</package>
