"""The merge stack's shared world model (ROS-free except ros_io and planner_node)."""
