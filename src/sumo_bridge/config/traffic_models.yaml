# The paper's five traffic models (Section VI). A traffic model is data: add one here, no code change needed.
# headway_min/max: front-to-front time gap between consecutive highway cars, s, drawn uniformly (not quantised).
# speed: the highway cars' desired and initial speed, m/s.
# driver: how the highway cars drive (sumo_bridge.scenario.DriverParams: model krauss | idm, their parameters, and
#   the imperfections sigma, action_step, speed_dev). Krauss keeps a gap >= min_gap + speed*tau, so tau 0.4 s and
#   min_gap 0.5 m are what carries 1.2 s headways at 7 m/s (3.4 m bumper gap); tau 0.5 + min_gap 1 (4.5 m) cannot.
heavy: &heavy
  headway_min: 1.2
  headway_max: 2.0
  speed: 7.0
  driver: &krauss {tau: 0.4, min_gap: 0.5, sigma: 0.0, accel: 4.5, decel: 6.0, emergency_decel: 6.0, length: 5.0}
slow: *heavy            # Table II calls the heavy model "slow"
medium:
  headway_min: 1.8
  headway_max: 2.6
  speed: 7.0
  driver: *krauss
low:
  headway_min: 2.4
  headway_max: 3.2
  speed: 7.0
  driver: *krauss
moderate:
  headway_min: 1.2
  headway_max: 2.0
  speed: 11.0
  driver: *krauss
fast:
  headway_min: 1.2
  headway_max: 2.0
  speed: 15.0
  driver: *krauss
