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
