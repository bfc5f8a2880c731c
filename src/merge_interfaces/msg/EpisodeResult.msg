# The outcome and metrics of one finished episode.
uint8 MERGED=1
uint8 CRASHED=2
uint8 TIMED_OUT=3
std_msgs/Header header
uint32 episode_id
string traffic_model
uint64 seed
uint8 outcome
uint32 ticks                 # ticks simulated
float64 time_to_merge        # s, sim time from start to merged (NaN unless MERGED)
float64 mean_abs_jerk        # m/s^3, mean |applied jerk| over the episode's ticks
float64 min_gap              # m, smallest bumper-to-bumper gap between the ego and a car on its route (inf if none)
float64 max_highway_brake    # m/s^2, strongest deceleration of any highway car during the episode (>= 0)
# what the merge imposes on the highway cars behind the ego, from when it reaches the merge area
# (merge_world/imposed_braking.py; the thresholds are config/scenario.yaml's imposed_braking)
float64 imposed_max_brake    # m/s^2, strongest deceleration of a car behind the ego (>= 0)
uint32 hard_braking_cars     # cars behind the ego that braked harder than comfortable_decel
bool imposed_at_limit        # a car behind the ego braked at the drivers' limit (limit_decel)
bool follower_standstill     # a moving car behind the ego came to a standstill
float64 initial_speed        # m/s, the ego's start speed
uint32 fallback_commands     # ticks on which the bridge applied its fallback (no valid command in time)
uint32 rejected_commands     # commands rejected (NaN, wrong tick, ...)
uint32 degraded_commands     # commands whose source was "fallback" (a planner missing)
bool degraded                # any bridge fallback or degraded command in the episode
# the ticks by what drove them: the reason (JerkCommand.reason, e.g. the supervisor's rule) of each applied command,
# "bridge_fallback" for the bridge's own fallback; parallel arrays, counts sum to ticks
string[] command_reasons
uint32[] command_reason_counts
# inputs the graph's nodes dropped during the episode (merge_world.guard: "NODE/REASON", e.g.
# "st_planner/repeated", "merge_supervisor/too_short"), from their /diagnostics reports; parallel arrays
string[] dropped_input_reasons
uint32[] dropped_input_counts
