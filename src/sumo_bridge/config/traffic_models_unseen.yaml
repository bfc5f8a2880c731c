# Traffic that no shipped policy was trained on: each differs from every training model (config/traffic_models.yaml)
# in density, speed or driver. Read as a user's traffic file (the tools' --traffic-file), from the checkout or the
# install space (share/sumo_bridge/config):
#   scripts/evaluate.py --traffic-file src/sumo_bridge/config/traffic_models_unseen.yaml --traffic crawl ...
crawl:            # a queue creeping past the ramp: dense, far slower than any training model, softer drivers
  headway_min: 2.0
  headway_max: 3.0
  speed: 3.0
  driver: {tau: 0.4, min_gap: 0.5, accel: 2.5, decel: 4.5, emergency_decel: 6.0, length: 5.0}
sparse_slow:      # wide gaps at low speed, cautious drivers with long standstill gaps and shorter cars
  headway_min: 3.0
  headway_max: 4.5
  speed: 4.0
  driver: {tau: 0.6, min_gap: 1.0, accel: 2.5, decel: 4.5, emergency_decel: 6.0, length: 4.5}
dense_fast:       # faster than any training model at the heavy model's headways, IDM drivers
  headway_min: 1.2
  headway_max: 1.8
  speed: 20.0
  driver: {model: idm, tau: 0.6, min_gap: 1.0, accel: 3.0, decel: 5.0, emergency_decel: 7.0, length: 5.0}
sloppy:           # the medium model's density at 9 m/s with imperfect drivers: dawdling, slow to react, unequal
  headway_min: 1.6
  headway_max: 2.6
  speed: 9.0
  driver: {tau: 0.5, min_gap: 1.0, sigma: 0.5, accel: 3.0, decel: 5.0, emergency_decel: 7.0, length: 5.0,
           action_step: 0.4, speed_dev: 0.1}
