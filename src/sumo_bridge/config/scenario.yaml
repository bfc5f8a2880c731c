# The episode rules of the paper's merge task (Sections II and VI); the ego's limits are the shared vehicle model's
# (share/merge_world/config/vehicle_model.yaml).
tick: 0.2              # s
time_limit: 100.0      # s
sensor_range: 125.0    # m
merge_distance: 50.0   # m along the highway past the junction
conflict_lateral: 2.0  # m: where the ramp's junction lane comes this close to the highway's, the routes join
highway_end_margin: 5.0
ego:
  length: 5.0
  start_speed_min: 5.0
  start_speed_max: 25.0
# braking the merge imposes on the highway cars behind the ego (merge_world/imposed_braking.py): from when the ego
# is within merge_area of the merge point, the cars up to follower_range behind it
imposed_braking:
  merge_area: 30.0          # m
  follower_range: 100.0     # m
  comfortable_decel: 3.0    # m/s^2: harder braking counts the car in hard_braking_cars
  limit_decel: 6.0          # m/s^2: the highway drivers' limit (traffic_models.yaml: decel)
  standstill_speed: 0.1     # m/s
