# Parameters of the sumo_bridge node (validated at start-up: an unknown key or a bad value stops the node and names it).
sumo_bridge:
  ros__parameters:
    traffic_model: heavy     # key of config/traffic_models.yaml
    seed: 0                  # episode k uses seed + k
    episodes: 0              # > 0: run this many episodes, then exit; 0: wait for /merge/reset calls
    mode: lockstep           # lockstep | free_running
    command_deadline: 0.5    # s wall (lockstep): fallback if no valid command for the tick by then
    real_time_factor: 1.0    # free_running only
    fallback: brake          # brake (towards -fallback_decel within the jerk limits) | hold (zero jerk)
    fallback_decel: 2.0      # m/s^2
    start_timeout: 120.0     # s wall to wait for the graph before the first episode; then the bridge exits with an error
    min_subscribers: 1       # world-state subscribers to wait for before the first episode (run.sh sets the graph's)
    min_result_subscribers: 0  # episode-result subscribers to wait for too (run.sh: 1, its own)
    start_delay: 0.5         # s wall after they appear, for the rest of the graph's discovery
    sensor_model: ""         # what the graph sees of the highway cars: perfect | moderate | strong (config/sensor_models.yaml); "": $MERGE_SENSOR_MODEL, else perfect
