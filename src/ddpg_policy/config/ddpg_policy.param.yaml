# Parameters of the ddpg_policy node.
ddpg_policy:
  ros__parameters:
    model_dir: package://ddpg_policy/models/heavy   # a deployable artefact folder: actor.pt + metadata.json
    rollout_ticks: 5          # n of Algorithm 1: the planned RL trajectory's length in ticks
    publish_command: false    # true: the RL policy commands the ego directly (agent "rl")
    # The traffic-sensing switch (docs/traffic_switch.md): true runs, each tick, the policy of switch_models whose
    # training traffic is nearest to the speeds and headways seen in the episode (model_dir unused); none fits ->
    # the supervisor runs ST alone (rule rl_unavailable).
    switch: false
    switch_models:
      - package://ddpg_policy/models/heavy
      - package://ddpg_policy/models/medium
      - package://ddpg_policy/models/low
      - package://ddpg_policy/models/moderate
      - package://ddpg_policy/models/fast
    switch_speed_tolerance: 0.2     # relative: fits sensed speeds within +-20% of the training speed
    switch_headway_tolerance: 0.3   # s: fits sensed headways within 0.3 s of the training range
    switch_min_headways: 10         # headway samples before any policy is chosen
    switch_max_track_residual: 0.1  # m: no policy fits when the median track residual exceeds this (noisy sensing)
