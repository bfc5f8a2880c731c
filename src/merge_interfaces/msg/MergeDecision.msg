# What the merge supervisor (Algorithm 1) decided for one tick.
std_msgs/Header header
uint32 episode_id
uint32 tick
string controller        # "rl", "st", or "fallback"
string rule              # which rule fired: "rl_safe", "rl_unavailable" (no policy fits the traffic sensed),
                         #   "rl_rollout_unsafe", "rl_rollout_discourteous",
                         #   "rl_terminal_unsafe", "st_strictly_better", "rl_standing_still", "rl_too_slow",
                         #   "rl_missing", "rl_terminal_unanswered" (the terminal-state plan came too late),
                         #   "st_missing"; with mode st or rl: "st_only", "rl_only"
                         #   (docs/interface.md)
float64 jerk             # m/s^3, the command published
float64 decision_time    # s, wall time spent in Algorithm 1 for this tick (its computations, not the waits for inputs)
