# The world as the bridge sees it at one simulation tick (published every 0.2 s of sim time).
std_msgs/Header header   # stamp: simulation time of this tick; frame_id: "map"
uint32 episode_id        # increments with every reset
uint32 tick              # tick index within the episode, 0 at reset; a command answering this state carries it
float64 dt               # s, tick length
float64 merge_s          # m, path coordinate of the merge (conflict) point on the ego's route
float64 goal_s           # m, path coordinate at which the ego counts as merged
float64 conflict_s       # m, path coordinate where the conflict area starts (the junction's entry, <= merge_s):
                         #   from here on the highway drivers yield to the ego; 0: not known (merge_s is used)
float64 sensor_range     # m, vehicles farther than this from the ego are not listed
VehicleState ego
VehicleState[] vehicles  # other vehicles within sensor_range, sorted by s (ascending)
