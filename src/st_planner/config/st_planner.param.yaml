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
    # courtesy (beyond the paper, st_planner/config.py; false: the paper's planner): the cars behind the ego are
    # followers that react to it (merge_world.courtesy), not obstacles, and what the plan imposes on them is a cost;
    # the ego waits before the conflict area (the junction's entry) instead of creeping into it. Off in the product:
    # inside Algorithm 1, with the shipped policies, it imposes more braking than the paper's planner does
    # (docs/courtesy.md). Turn it on for a run with --param st_planner:courtesy:=true.
    courtesy: false
    w_courtesy: 10.0                  # per (m/s^2)^2 of imposed deceleration above the comfortable level
    courtesy_comfortable_decel: 2.5   # m/s^2 (the imposed-braking metric counts beyond 3)
    w_courtesy_limit: 30.0            # once the follower would have to brake beyond its limit
    courtesy_limit_decel: 6.0         # m/s^2, the follower's limit (vehicle_model.yaml: follower.decel)
    hold_before_conflict: true
