# Parameters of the ddpg_policy node.
ddpg_policy:
  ros__parameters:
    model_dir: package://ddpg_policy/models/heavy   # a deployable artefact folder: actor.pt + metadata.json
    rollout_ticks: 5          # n of Algorithm 1: the planned RL trajectory's length in ticks
    publish_command: false    # true: the RL policy commands the ego directly (agent "rl")
