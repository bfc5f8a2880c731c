# The episode rules and ego limits of the paper's merge task (Sections II and VI).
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
  speed_max: 30.0
  accel_min: -6.0
  accel_max: 4.5
  jerk_min: -5.0
  jerk_max: 5.0
