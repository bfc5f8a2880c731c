# The vehicle model every node and tool shares (merge_world.vehicle.VehicleModel; unknown keys are rejected).
# The bridge clips the ego's commands to these limits; the planners, the policy's rollout and the supervisor plan
# and check with the same limits and the same prediction of the other cars. The paper's values (Section VI).
limits:                 # the ego
  speed_min: 0.0        # m/s
  speed_max: 30.0       # m/s
  accel_min: -6.0       # m/s^2
  accel_max: 4.5        # m/s^2
  jerk_min: -5.0        # m/s^3
  jerk_max: 5.0         # m/s^3
prediction:             # f-hat (merge_world.prediction): a highway car keeps its speed unless it closes on its leader
  dt: 0.1               # s, integration step (divides the 0.2 s tick and the ST lattice's 0.3 s step)
  headway: 1.0          # s: a car brakes when its bumper gap is below speed * headway + standstill ...
  standstill: 2.0       # m
  max_decel: 4.0        # m/s^2 ... and it is faster than its leader, at most this hard
follower:               # the highway car behind a merged ego reacts as a Krauss driver (merge_world.courtesy): what
                        # the ST planner's courtesy cost and Algorithm 1's courtesy check read. The shipped drivers':
  tau: 0.4              # s, its reaction time
  min_gap: 0.5          # m, the gap it keeps at a standstill
  decel: 6.0            # m/s^2, its braking limit
  leader_decel: 6.0     # m/s^2, how hard it assumes the ego can brake
  step: 0.2             # s between its speed decisions
  horizon: 10.0         # s of its reaction simulated
  range: 100.0          # m behind the ego within which a car is its follower
  ego_speed_max: 30.0   # m/s, the ego's acceleration is assumed to end here
