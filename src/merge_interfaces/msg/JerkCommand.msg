# The ego's command for one tick.
std_msgs/Header header   # stamp: sim time of the world state it answers
uint32 episode_id
uint32 tick              # must equal the world-state tick it answers; other ticks are rejected by the bridge
float64 jerk             # m/s^3; the bridge clips it to the vehicle model's jerk limits (vehicle_model.yaml:
                         #   [-5, 5] shipped) and then to its acceleration and speed limits; the supervisor
                         #   sends it within the jerk limits
string source            # "st", "rl", "combined", "fallback", ...
string reason            # free text: the rule or fallback that produced it
