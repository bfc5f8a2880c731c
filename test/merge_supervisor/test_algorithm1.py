"""Each rule of Algorithm 1 on constructed scenes, with scripted policies."""
from __future__ import annotations

import pytest

from merge_supervisor.algorithm1 import SupervisorConfig, decide, is_unsafe, min_centre_clearance
from st_planner.planner import STPlanner
from merge_world.scenes import MERGE_S, make_snapshot


@pytest.fixture(scope="module")
def planner():
    return STPlanner()


def const(j):
    return lambda snap: j


def test_clearance_is_a_centre_distance_on_the_route():
    snap = make_snapshot(ego_s=MERGE_S + 20.0, ego_v=10.0, cars=[(MERGE_S + 30.1, 10.0)])
    # car rear at +25.1, ego front at +20: bumper gap 5.1, centre distance 10.1
    assert min_centre_clearance(snap) == pytest.approx(10.1)
    assert not is_unsafe(snap, 5.1)
    close = make_snapshot(ego_s=MERGE_S + 20.0, ego_v=10.0, cars=[(MERGE_S + 25.05, 10.0)])
    assert is_unsafe(close, 5.1)  # 0.05 m bumper gap
    # a car that has not reached the merge point is not on the ego's route
    assert min_centre_clearance(make_snapshot(ego_s=100.0, cars=[(MERGE_S - 1.0, 10.0)])) == float("inf")


def test_safe_smooth_rl_is_used(planner):
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=20.0, cars=[(MERGE_S + 120.0, 20.0)])
    d = decide(snap, const(0.0), planner.plan)
    assert (d.controller, d.rule) == ("rl", "rl_safe") and d.jerk == 0.0
    assert len(d.rl_states) == 6  # x_0..x_5


def test_unsafe_rollout_hands_over_to_st(planner):
    # 8 m/s faster than the car 6 m ahead, and the policy accelerates: the rollout closes to < 0.1 m
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=15.0, cars=[(MERGE_S + 21.0, 7.0)])
    d = decide(snap, const(5.0), planner.plan)
    assert (d.controller, d.rule) == ("st", "rl_rollout_unsafe")
    assert d.unsafe_tick is not None and 1 <= d.unsafe_tick <= 5
    assert d.jerk == pytest.approx(planner.plan(snap).jerk_command)


def test_unsafe_terminal_state_hands_over_to_st(planner):
    # a stopped car 40 m ahead: 5 ticks at full speed stay clear, but from there no stop is possible
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=25.0, ego_a=4.5, cars=[(MERGE_S + 60.0, 0.0)])
    d = decide(snap, const(5.0), planner.plan)
    assert d.unsafe_tick is None
    assert (d.controller, d.rule) == ("st", "rl_terminal_unsafe")


def test_st_strictly_better(planner):
    # free road: ST accelerates smoothly towards 30 m/s; a jerky RL that brakes travels less with more jerk
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=15.0, cars=[])
    wobble = iter([-5.0, 5.0, -5.0, 5.0, -5.0] * 3)
    d = decide(snap, lambda s: next(wobble), planner.plan)
    assert (d.controller, d.rule) == ("st", "st_strictly_better")
    d2 = decide(snap, lambda s: -5.0 if s.tick % 2 == 0 else 5.0, planner.plan,
                SupervisorConfig(strictly_better=False))
    assert (d2.controller, d2.rule) == ("rl", "rl_safe")


def test_rl_standing_still(planner):
    snap = make_snapshot(ego_s=100.0, ego_v=0.0, ego_a=0.0, cars=[(MERGE_S + 60.0, 7.0)])
    d = decide(snap, const(-5.0), planner.plan)
    assert (d.controller, d.rule) == ("st", "rl_standing_still")


def test_the_planners_feasible_plans_pass_the_terminal_clearance():
    """The QP corridor keeps more than the bumper gap d_min leaves (0.1 m for 5 m cars): else the terminal check
    rejects ST plans that the planner itself calls feasible (with a 0.05 m corridor: 2-6 a medium episode). The
    paper's planner: the courteous one lets its followers react, which f-hat and the terminal check do not."""
    import numpy as np

    from merge_offline.agents import make_agent, paper_st_config, paper_supervisor_config
    from merge_supervisor.algorithm1 import plan_min_centre_clearance
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    agent = make_agent("combined", trained_on="medium", st_config=paper_st_config(),
                       supervisor_config=paper_supervisor_config())
    plans, plan = [], agent.planner.plan
    agent.planner.plan = lambda snap: plans.append((snap, plan(snap))) or plans[-1][1]
    sim = MergeSimulation()
    try:
        for seed in (1000000, 1000002):
            run_episode(sim, agent, "medium", seed, episode_id=1)
    finally:
        sim.close()
    feasible = [(s, p) for s, p in plans if p.feasible]
    assert len(feasible) > 200
    worst = min(plan_min_centre_clearance(s, np.asarray(p.t), np.asarray(p.s)) for s, p in feasible)
    assert worst >= agent.cfg.d_min, f"a feasible ST plan comes within {worst:.3f} m (centre distance)"


def test_a_rollout_that_forces_the_car_behind_to_brake_hard_is_not_safe_enough_with_the_courtesy_check(planner):
    # the policy creeps into the junction 5 m ahead of a 7 m/s highway car, which then has to brake at its limit
    snap = make_snapshot(ego_s=151.5, ego_v=2.0, cars=[(147.0, 7.0), (185.0, 7.0)], conflict_s=152.0)
    paper = decide(snap, const(0.0), planner.plan)
    assert paper.rule != "rl_rollout_discourteous" and paper.unsafe_tick is None
    courteous = decide(snap, const(0.0), planner.plan, SupervisorConfig(courtesy=True))
    assert (courteous.controller, courteous.rule) == ("st", "rl_rollout_discourteous")
    assert courteous.jerk == pytest.approx(planner.plan(snap).jerk_command)
    # the same rollout with the car far behind imposes nothing: the courtesy check lets it through
    far = make_snapshot(ego_s=151.5, ego_v=2.0, cars=[(60.0, 7.0), (185.0, 7.0)], conflict_s=152.0)
    assert decide(far, const(0.0), planner.plan, SupervisorConfig(courtesy=True)).rule != "rl_rollout_discourteous"


def test_a_policy_that_crawls_smoothly_keeps_the_ego_in_the_paper_and_hands_over_once_its_lag_exceeds_the_budget(
        planner):
    """Free road, 5 m/s: ST accelerates; a policy that brakes gently travels less with far less jerk. The paper's
    rules keep it on every tick (not standing still, and not both slower and jerkier). The liveness rule counts the
    shortfall per tick, (d_ST - d_RL) / k, and hands over on the tick the sum passes the budget."""
    from merge_supervisor.algorithm1 import ProgressLag
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=5.0, cars=[])
    crawl = const(-0.3)
    cfg = SupervisorConfig(liveness=True, liveness_ratio=1.0, liveness_budget=2.0)
    paper = decide(snap, crawl, planner.plan)
    assert (paper.controller, paper.rule) == ("rl", "rl_safe")
    d_st = paper.st_plan.s[5] - paper.st_plan.s[0]
    d_rl = paper.rl_states[5].ego.s - paper.rl_states[0].ego.s
    per_tick = (d_st - d_rl) / 5
    assert 0 < d_rl < d_st and per_tick > 0.05
    lag, rules = ProgressLag(), []
    for _ in range(int(2.0 / per_tick) + 2):
        rules.append(decide(snap, crawl, planner.plan, cfg, lag=lag).rule)
    first = rules.index("rl_too_slow")
    assert set(rules[:first]) == {"rl_safe"} and set(rules[first:]) == {"rl_too_slow"}
    assert first == int(2.0 / per_tick)           # the tick on which the summed shortfall passes 2 m
    assert lag.value == pytest.approx(per_tick * len(rules))
    # the paper's Algorithm 1 (liveness off) keeps the policy however long it crawls
    assert {decide(snap, crawl, planner.plan, SupervisorConfig(), lag=ProgressLag()).rule for _ in range(3)} == \
        {"rl_safe"}


def test_a_rollout_ahead_of_st_pays_the_lag_back(planner):
    """The lag never goes below 0, and a rollout that travels more than the ST plan reduces it: a policy behind on
    some ticks and ahead on others keeps the ego."""
    from merge_supervisor.algorithm1 import ProgressLag
    cfg = SupervisorConfig(liveness=True, liveness_ratio=1.0, liveness_budget=2.0)
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=5.0, cars=[])
    lag = ProgressLag()
    lag.value = 1.5
    d = decide(snap, const(5.0), planner.plan, cfg, lag=lag)   # full throttle: ahead of ST's smooth acceleration
    d_st = d.st_plan.s[5] - d.st_plan.s[0]
    d_rl = d.rl_states[5].ego.s - d.rl_states[0].ego.s
    assert d_rl > d_st and lag.value == pytest.approx(max(0.0, 1.5 + (d_st - d_rl) / 5))
    assert d.rule != "rl_too_slow"
    lag.value = 0.0
    decide(snap, const(5.0), planner.plan, cfg, lag=lag)
    assert lag.value == 0.0


def test_once_behind_the_policy_gets_the_ego_back_only_when_it_has_made_up_the_whole_lag(planner):
    from merge_supervisor.algorithm1 import ProgressLag
    cfg = SupervisorConfig(liveness=True, liveness_ratio=1.0, liveness_budget=2.0)
    snap = make_snapshot(ego_s=MERGE_S + 10.0, ego_v=5.0, cars=[])
    lag = ProgressLag()
    lag.value = 2.5
    assert decide(snap, const(-0.3), planner.plan, cfg, lag=lag).rule == "rl_too_slow" and lag.behind
    before = lag.value
    ahead = decide(snap, const(5.0), planner.plan, cfg, lag=lag)       # ahead of ST, but the lag is not 0 yet
    assert 0 < lag.value < before and (ahead.controller, ahead.rule) == ("st", "rl_too_slow")
    while lag.value > 0:
        last = decide(snap, const(5.0), planner.plan, cfg, lag=lag)
    assert not lag.behind and last.rule == "rl_safe"


@pytest.mark.parametrize("field, value, message", [("liveness_ratio", 0.0, "liveness_ratio must be in"),
                                                   ("liveness_ratio", 1.5, "liveness_ratio must be in"),
                                                   ("liveness_budget", -1.0, "liveness_budget must be >= 0")])
def test_a_bad_liveness_setting_is_refused(field, value, message):
    from merge_world.config import ConfigError
    with pytest.raises((ConfigError, ValueError), match=message):
        SupervisorConfig(liveness=True, **{field: value})
