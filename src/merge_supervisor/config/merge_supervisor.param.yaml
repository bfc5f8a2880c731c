# Parameters of the merge_supervisor node (Algorithm 1).
merge_supervisor:
  ros__parameters:
    mode: combined         # combined (Algorithm 1) | st | rl (one planner alone, same tick checks)
    rollout_ticks: 5       # n: RL rollout length, ticks
    d_min: 5.1             # m, centre distance (5 m car + 0.1 m)
    strictly_better: true  # the "ST strictly better" comparison (lines 21-23)
    courtesy: false        # an extension (false: the paper's Algorithm 1): a rollout imposing more than
    courtesy_decel: 3.0    #   courtesy_decel m/s^2 on the car behind is not safe enough ("rl_rollout_discourteous");
                           #   off in the product: with the shipped policies it imposes more (docs/courtesy.md)
    liveness: false        # an extension (false: the paper's Algorithm 1): ST takes over ("rl_too_slow") once the
    liveness_ratio: 0.9    #   policy's rollouts have fallen behind liveness_ratio x the ST plans' progress by more
    liveness_budget: 5.0   #   than liveness_budget m over the episode (docs/liveness.md)
    input_deadline: 0.3    # s wall: fallbacks after this (below the bridge's command_deadline)
    fallback_decel: 2.0    # m/s^2
    st_plan_topic: /merge/st_plan
    st_plan_service: /merge/st_plan_from_state
    # the ST plan from the RL rollout's terminal state: local = the terminal_planner plug-in in this process (the
    # st_planner library), configured from that node's parameter file (the st_planner node's plan, without a DDS
    # round trip per tick); service = ask st_plan_service (any planner behind the contract, e.g. gap_planner: see
    # supervisor_via_service in config/graph.yaml)
    terminal_plan: local
    terminal_planner: st_planner.node:planner_from_params
    terminal_planner_params: package://st_planner/config/st_planner.param.yaml
    terminal_planner_node: st_planner
    rl_plan_topic: /merge/rl_plan
    # what the plan inputs request of the planners' writers: transient_local (an answer sent before the two ends
    # matched still arrives; merge_world.ros_io.answer_qos) or volatile (for a planner that publishes only that)
    plan_durability: transient_local
