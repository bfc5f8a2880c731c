<?xml version="1.0"?>
<package format="3">
  <name>st_planner</name>
  <version>0.1.0</version>
  <description>S-T lattice DP + OSQP speed planner (the MPC) and its node.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_world</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- pip only (no rosdep key; requirements.txt pins them): osqp, numba -->
  <export><build_type>ament_python</build_type></export>
</package>
