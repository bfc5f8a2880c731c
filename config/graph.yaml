# The node graph scripts/run.sh starts. A node is a console script of a colcon package plus its parameter file;
# an agent is the list of nodes that, with the bridge, close the loop. Put another planner in place of ours by
# adding a node here and naming it in an agent: the bridge and the supervisor need no change.
nodes:
  sumo_bridge:  {package: sumo_bridge, executable: sumo_bridge_node, params: config/sumo_bridge.param.yaml}
  gap_seeking:  {package: sumo_bridge, executable: gap_seeking_node}
  st_planner:   {package: st_planner, executable: st_planner_node, params: config/st_planner.param.yaml}
  st_commander: {package: st_planner, executable: st_planner_node, params: config/st_planner.param.yaml,
                 overrides: ["publish_command:=true"]}
agents:
  gap_seeking: [gap_seeking]
  st: [st_commander]
default_agent: st
