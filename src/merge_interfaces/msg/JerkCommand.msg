# The ego's command for one tick.
std_msgs/Header header   # stamp: sim time of the world state it answers
uint32 episode_id
uint32 tick              # must equal the world-state tick it answers; other ticks are rejected by the bridge
float64 jerk             # m/s^3; the bridge clips to [-5, 5] and then to the acceleration and speed limits
string source            # "st", "rl", "combined", "fallback", ...
string reason            # free text: the rule or fallback that produced it
