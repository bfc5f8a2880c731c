<?xml version="1.0"?>
<package format="3">
  <name>merge_world</name>
  <version>0.1.0</version>
  <description>The merge stack's shared world model: snapshots and route, ego kinematics and limits, the prediction
    model f-hat, the config loader, the ROS helpers, topic names and the planner node base. No simulator.</description>
  <maintainer email="merge-stack@example.com">merge stack</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>merge_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip only (no rosdep key; requirements.txt pins them): numba -->
  <export><build_type>ament_python</build_type></export>
</package>
