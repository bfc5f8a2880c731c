# The ego's route through the map: the path it drives (ramp, junction, highway past the merge), with its merge point
# and goal. Published by the world-state source (the bridge, a replay, a perception stack) on /merge/route with
# transient-local durability (latched, depth 1): a node that starts late still receives it. A node that needs
# geometry (the path's (x, y) at a predicted s) builds it from this message; WorldState does not repeat it.
std_msgs/Header header   # frame_id: "map"; stamp: when the route was set
float64[] s              # m, path coordinate of each point (0 = the ego's start), strictly increasing
float64[] x              # m, map frame, the route's centre line at s
float64[] y              # m, map frame
float64 merge_s          # m, path coordinate of the merge (conflict) point
float64 goal_s           # m, path coordinate at which the ego counts as merged
