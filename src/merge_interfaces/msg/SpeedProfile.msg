# A planned longitudinal motion of the ego along its route, on a time grid starting at the answered tick.
std_msgs/Header header   # stamp: sim time of the world state it answers
uint32 episode_id
uint32 tick              # the world-state tick this plan answers
string planner           # who planned it: "st", "rl", "idm", ...
bool feasible            # false: no collision-free plan was found; the samples are a braking profile
string reason            # why infeasible / which fallback, empty when feasible and nominal
float64 cost             # planner-specific objective value (dimensionless), NaN if not defined
float64 jerk_command     # m/s^3, jerk to apply over the next tick (what the planner would command)
float64[] t              # s, sample times relative to header.stamp (t[0] = 0 is the current state)
float64[] s              # m, ego front-bumper path coordinate (same frame as WorldState)
float64[] v              # m/s
float64[] a              # m/s^2
float64[] j              # m/s^3, jerk over the interval ending at each sample (j[0] = 0)
