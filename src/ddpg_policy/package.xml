<?xml version="1.0"?>
<package format="3">
  <name>ddpg_policy</name>
  <version>0.1.0</version>
  <description>The DDPG merge policy: the deployable torch artefact, the shipped models and the policy node.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip only (no rosdep key; requirements.txt pins them): torch -->
  <export><build_type>ament_python</build_type></export>
</package>
