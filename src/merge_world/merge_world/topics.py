"""The graph's default topic and service names (docs/interface.md). Every node takes its inputs and outputs as
parameters defaulting to these, and ROS remapping (``-r from:=to``) works on top."""
WORLD_TOPIC = "/merge/world_state"          # WorldState, every tick (the world-state source: the bridge)
ROUTE_TOPIC = "/merge/route"                # EgoRoute, latched: the ego's route (its path, merge point, goal)
COMMAND_TOPIC = "/merge/jerk_command"       # JerkCommand: the ego's jerk for one tick
RESULT_TOPIC = "/merge/episode_result"      # EpisodeResult
RESET_SERVICE = "/merge/reset"              # ResetEpisode
ST_PLAN_TOPIC = "/merge/st_plan"            # SpeedProfile: the planner's plan from the current state
ST_PLAN_SERVICE = "/merge/st_plan_from_state"  # PlanFromState: a plan from a given (predicted) state
RL_PLAN_TOPIC = "/merge/rl_plan"            # SpeedProfile: the policy's rollout
DECISION_TOPIC = "/merge/decision"          # MergeDecision: Algorithm 1's rule per tick
MARKER_TOPIC = "/merge/markers"             # visualization_msgs/MarkerArray (Foxglove's 3D panel)
CLOCK_TOPIC = "/clock"
DIAGNOSTICS_TOPIC = "/diagnostics"         # diagnostic_msgs/DiagnosticArray: each node's health, its drops per reason
