# The node graph merge_run (scripts/run.sh) starts, validated on load (merge_launch.description). A node reads like
# a launch_ros Node: a package's executable, an optional name and namespace, parameters (installed parameter files,
# package://PKG/PATH as ROS names package resources, and {name: value} mappings, applied in order) and remappings
# ([from, to]). An agent is the list of nodes that, with the bridge, close the loop. Put another planner in place of
# ours by adding a node here and naming it in an agent: the bridge and the supervisor need no change (the supervisor
# reads its plan topics and service names from its parameters; the supervisor of an agent with another planner must
# take the terminal-state plan from that planner's service: supervisor_via_service). merge_run --graph FILE runs a
# description of your own.
nodes:
  sumo_bridge:
    {package: sumo_bridge, executable: sumo_bridge_node, parameters: [package://sumo_bridge/config/sumo_bridge.param.yaml]}
  gap_seeking: {package: gap_planner, executable: gap_seeking_node}
  st_planner:
    {package: st_planner, executable: st_planner_node, parameters: [package://st_planner/config/st_planner.param.yaml]}
  # a different planner behind the same contract (docs/interface.md): publishes /merge/st_plan, serves the service
  gap_planner:
    {package: gap_planner, executable: gap_planner_node, parameters: [package://gap_planner/config/gap_planner.param.yaml]}
  ddpg_policy:
    {package: ddpg_policy, executable: ddpg_policy_node, parameters: [package://ddpg_policy/config/ddpg_policy.param.yaml]}
  # node_class: the node's rclpy class, so that merge_run --record-in can run the recorder in its process
  supervisor:
    package: merge_supervisor
    executable: merge_supervisor_node
    parameters: [package://merge_supervisor/config/merge_supervisor.param.yaml]
    node_class: "merge_supervisor.node:MergeSupervisor"
  # Algorithm 1 over whatever planner serves st_plan_service (the terminal-state plan by DDS, not in-process)
  supervisor_via_service:
    package: merge_supervisor
    executable: merge_supervisor_node
    parameters: [package://merge_supervisor/config/merge_supervisor.param.yaml, {terminal_plan: service}]
    node_class: "merge_supervisor.node:MergeSupervisor"
  supervisor_st:
    package: merge_supervisor
    executable: merge_supervisor_node
    parameters: [package://merge_supervisor/config/merge_supervisor.param.yaml, {mode: st}]
    node_class: "merge_supervisor.node:MergeSupervisor"
  # beyond the paper: the policy of the traffic sensed (docs/traffic_switch.md), and Algorithm 1 with its liveness
  # rule (docs/liveness.md)
  ddpg_policy_switch:
    package: ddpg_policy
    executable: ddpg_policy_node
    parameters: [package://ddpg_policy/config/ddpg_policy.param.yaml, {switch: true}]
  supervisor_liveness:
    package: merge_supervisor
    executable: merge_supervisor_node
    parameters: [package://merge_supervisor/config/merge_supervisor.param.yaml, {liveness: true}]
    node_class: "merge_supervisor.node:MergeSupervisor"
  supervisor_rl:
    package: merge_supervisor
    executable: merge_supervisor_node
    parameters: [package://merge_supervisor/config/merge_supervisor.param.yaml, {mode: rl}]
    node_class: "merge_supervisor.node:MergeSupervisor"
  # recording (merge_recorder): started before the rest of the graph by a recorded run (merge_run --record [PATH])
  recorder: {package: merge_recorder, executable: recorder_node}   # parameters: see recorder_node.py
  scene_markers: {package: merge_recorder, executable: scene_markers_node}
  # the graph served to Foxglove over its WebSocket protocol (merge_run --live-view [HOST:]PORT)
  live_view:
    {package: merge_live_view, executable: live_view_node, parameters: [package://merge_live_view/config/live_view.param.yaml]}
  # fault injection (merge_run --relay): drops / delays one topic between two nodes
  fault_relay: {package: sumo_bridge, executable: fault_relay_node}
agents:
  combined: [st_planner, ddpg_policy, supervisor]
  st: [st_planner, supervisor_st]
  rl: [ddpg_policy, supervisor_rl]
  gap_seeking: [gap_seeking]
  combined_gap: [gap_planner, ddpg_policy, supervisor_via_service]   # Algorithm 1 with gap_planner in place of st_planner
  product: [st_planner, ddpg_policy_switch, supervisor_liveness]      # the combined agent with the switch and liveness
default_agent: combined
bridge: sumo_bridge   # the node that steps the world and publishes each episode's result
# the nodes a recorded run adds (each one subscribes the world state; the bridge waits for them too); scene_markers
# joins them with --markers live (by default the markers are drawn into the file after the run)
recording: [recorder]
