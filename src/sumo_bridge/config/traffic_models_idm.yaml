# The paper's five traffic models with the same drivers under SUMO's Intelligent Driver Model instead of Krauss:
# tau is then the IDM's desired time headway T and min_gap its standstill gap s0; delta and stepping are SUMO's
# defaults. f-hat and the policies stay as they are: the mismatch is the point. Read as a user's traffic file (the
# tools' --traffic-file), from the checkout or the install space (share/sumo_bridge/config):
#   scripts/evaluate.py --traffic-file src/sumo_bridge/config/traffic_models_idm.yaml --traffic heavy_idm ...
heavy_idm:
  headway_min: 1.2
  headway_max: 2.0
  speed: 7.0
  driver: &idm {model: idm, tau: 0.4, min_gap: 0.5, accel: 4.5, decel: 6.0, emergency_decel: 6.0, length: 5.0,
                delta: 4.0, stepping: 0.25}
medium_idm:
  headway_min: 1.8
  headway_max: 2.6
  speed: 7.0
  driver: *idm
low_idm:
  headway_min: 2.4
  headway_max: 3.2
  speed: 7.0
  driver: *idm
moderate_idm:
  headway_min: 1.2
  headway_max: 2.0
  speed: 11.0
  driver: *idm
fast_idm:
  headway_min: 1.2
  headway_max: 2.0
  speed: 15.0
  driver: *idm
