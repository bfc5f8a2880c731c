# Parameters of the gap_planner node: an IDM-style gap follower answering the ST planner's contract.
gap_planner:
  ros__parameters:
    plan_topic: /merge/st_plan                  # the topic the supervisor reads as its ST plan
    plan_service: /merge/st_plan_from_state     # the service it calls for the terminal-state plan
    horizon_ticks: 25                           # profile length, ticks (0.2 s)
    d_min: 5.1                                  # m, centre distance: a closer predicted state -> infeasible
    desired_speed: 25.0                         # m/s
    time_gap: 0.8                               # s
