# Parameters of the st_planner node: the node keys of merge_world's PlannerNodeParams plus any scalar field of
# STPlannerConfig (st_planner/config.py). Omitted planner keys keep the paper's values; an unknown key stops start-up
# and is named. The limits and f-hat are the shared vehicle model's (vehicle_model_file).
st_planner:
  ros__parameters:
    publish_command: false   # true: the ST planner commands the ego directly (agent "st")
    # the paper's planner (Section VI): lattice 0.3 s x 0.05 m over 5 s and 150 m
    lattice_dt: 0.3
    ds: 0.05
    horizon: 5.0
    s_max: 150.0
    w1: 10000000.0
    w2: 10.0
    w3: 0.5
    w4: 10.0
    w5: 10.0
    v_star: 30.0
    d_c: 5.0
