"""Decisions do not depend on the order in which the supervisor's inputs arrive.

A plan that arrives before the world state it answers is used when the state comes. The terminal-state request waits for the planner's PlanFromState service until the input deadline
when the service is discovered after the plans arrive (first ticks, a restarted planner): the decision then does not
depend on discovery timing."""
from __future__ import annotations

import pytest
from merge_interfaces.msg import JerkCommand, MergeDecision, SpeedProfile, WorldState
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import ROOT, spin_until, start_node, stop, publish_route
from merge_world.ros_io import answer_qos, snapshot_to_msg
from sumo_bridge.simulation import MergeSimulation

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@pytest.mark.slow
def test_terminal_request_waits_for_a_late_service(ros):
    sim = MergeSimulation()
    snap = sim.reset("heavy", 3)
    sim.close()
    world = snapshot_to_msg(snap)
    world.episode_id, world.tick = 11, 0
    procs = {
        # the plan topic, but its service under another name: the supervisor's service has no server yet
        "st": start_node("st_planner", "st_planner_node", {"plan_service": "/merge/unused_plan_from_state"},
                         params_file="package://st_planner/config/st_planner.param.yaml", log_name="late_st"),
        "rl": start_node("ddpg_policy", "ddpg_policy_node", {"model_dir": str(ROOT / "models" / "heavy")},
                         params_file="package://ddpg_policy/config/ddpg_policy.param.yaml", log_name="late_rl"),
        "supervisor": start_node("merge_supervisor", "merge_supervisor_node", {"input_deadline": 30.0, "terminal_plan": "service"},
                                 params_file="package://merge_supervisor/config/merge_supervisor.param.yaml", log_name="late_sup"),
    }
    plans: list[int] = []
    decisions: list[MergeDecision] = []
    ros.create_subscription(SpeedProfile, "/merge/st_plan", lambda m: plans.append(m.tick), QOS)
    ros.create_subscription(SpeedProfile, "/merge/rl_plan", lambda m: plans.append(m.tick), QOS)
    ros.create_subscription(MergeDecision, "/merge/decision", decisions.append, QOS)
    ros.create_subscription(JerkCommand, "/merge/jerk_command", lambda m: None, QOS)   # the bridge's end
    pub = ros.create_publisher(WorldState, "/merge/world_state", QOS)
    route_pub = publish_route(ros)  # noqa: F841 (latched: kept while the nodes run)
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() >= 3, 60), "nodes did not subscribe"
        assert spin_until(ros, lambda: ros.count_publishers("/merge/rl_plan") > 0, 30)
        spin_until(ros, lambda: False, 1.0)
        pub.publish(world)
        assert spin_until(ros, lambda: len(plans) == 2, 20), "the planners did not answer tick 0"
        spin_until(ros, lambda: decisions, 1.0)
        assert not decisions, f"decided before the service existed: {decisions[0].rule}"
        # the service appears (a second planner process serving it, its plan topic out of the way)
        procs["late"] = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml",
                                   log_name="late_server",
                                   ros_args=["-r", "__node:=st_planner_late", "-r", "/merge/st_plan:=/merge/unused",
                                             "-r", "/merge/world_state:=/merge/unused_world"])
        assert spin_until(ros, lambda: decisions, 40), "no decision after the service appeared"
        assert decisions[0].tick == 0 and decisions[0].rule != "rl_terminal_unanswered", decisions[0].rule
        for name, p in procs.items():
            assert p.poll() is None, f"{name} exited (log/test/late_*.log)"
    finally:
        for p in procs.values():
            stop(p, timeout=15)


def test_a_plan_that_overtakes_its_world_state_is_used(ros):
    sup = start_node("merge_supervisor", "merge_supervisor_node", {"mode": "st", "input_deadline": 30.0},
                     params_file="package://merge_supervisor/config/merge_supervisor.param.yaml", log_name="early_sup")
    decisions: list[MergeDecision] = []
    ros.create_subscription(MergeDecision, "/merge/decision", decisions.append, QOS)
    ros.create_subscription(JerkCommand, "/merge/jerk_command", lambda m: None, QOS)   # the bridge's end
    world_pub = ros.create_publisher(WorldState, "/merge/world_state", QOS)
    route_pub = publish_route(ros)  # noqa: F841 (latched: kept while the nodes run)
    plan_pub = ros.create_publisher(SpeedProfile, "/merge/st_plan", answer_qos())
    sim = MergeSimulation()
    snap = sim.reset("heavy", 3)
    sim.close()
    try:
        assert spin_until(ros, lambda: world_pub.get_subscription_count() >= 1
                          and plan_pub.get_subscription_count() >= 1, 60), "the supervisor did not subscribe"
        spin_until(ros, lambda: False, 1.0)
        for tick in (0, 1):
            world = snapshot_to_msg(snap)
            world.episode_id, world.tick = 12, tick
            plan = SpeedProfile(episode_id=12, tick=tick, planner="st", feasible=True, jerk_command=0.25 * (tick + 1),
                                t=[0.0, 0.2], s=[0.0, 1.0], v=[5.0, 5.0], a=[0.0, 0.0], j=[0.0, 0.0])
            plan_pub.publish(plan)            # the plan first ...
            spin_until(ros, lambda: False, 0.3)
            world_pub.publish(world)          # ... then its world state
            assert spin_until(ros, lambda: len(decisions) == tick + 1, 10), f"no decision for tick {tick}"
            d = decisions[-1]
            assert (d.tick, d.rule, d.jerk) == (tick, "st_only", 0.25 * (tick + 1))
        assert sup.poll() is None
    finally:
        stop(sup, timeout=15)


@pytest.mark.parametrize("durability, rule", [("transient_local", "st_only"), ("volatile", "st_missing")])
def test_a_plan_sent_before_its_writer_matched_the_supervisor_still_decides(ros, durability, rule):
    """Discovery is not symmetric: a planner can see its first reader (a recorder, a checker), take tick 0 and
    publish its plan before its writer has matched the supervisor's reader. A transient local reader (the default)
    gets that plan on matching; a volatile one never does, and tick 0 falls back."""
    plan_pub = ros.create_publisher(SpeedProfile, "/merge/st_plan", answer_qos())
    plan_pub.publish(SpeedProfile(episode_id=13, tick=0, planner="st", feasible=True, jerk_command=0.75,
                                  t=[0.0, 0.2], s=[0.0, 1.0], v=[5.0, 5.0], a=[0.0, 0.0], j=[0.0, 0.0]))
    sup = start_node("merge_supervisor", "merge_supervisor_node",
                     {"mode": "st", "input_deadline": 2.0, "plan_durability": durability},
                     params_file="package://merge_supervisor/config/merge_supervisor.param.yaml",
                     log_name=f"late_match_{durability}")
    decisions: list[MergeDecision] = []
    ros.create_subscription(MergeDecision, "/merge/decision", decisions.append, QOS)
    ros.create_subscription(JerkCommand, "/merge/jerk_command", lambda m: None, QOS)   # the bridge's end
    world_pub = ros.create_publisher(WorldState, "/merge/world_state", QOS)
    route_pub = publish_route(ros)  # noqa: F841 (latched: kept while the nodes run)
    sim = MergeSimulation()
    world = snapshot_to_msg(sim.reset("heavy", 3))
    sim.close()
    world.episode_id, world.tick = 13, 0
    try:
        assert spin_until(ros, lambda: world_pub.get_subscription_count() >= 1, 60), "the supervisor did not subscribe"
        spin_until(ros, lambda: False, 0.5)
        world_pub.publish(world)
        assert spin_until(ros, lambda: decisions, 10), "no decision for tick 0"
        assert (decisions[0].tick, decisions[0].rule) == (0, rule)
        assert sup.poll() is None
    finally:
        stop(sup, timeout=15)


def test_a_writer_the_plan_input_cannot_match_is_named_with_the_remedy(ros):
    sup = start_node("merge_supervisor", "merge_supervisor_node", {"mode": "st"},
                     params_file="package://merge_supervisor/config/merge_supervisor.param.yaml",
                     log_name="incompatible_plan_writer")
    volatile = ros.create_publisher(SpeedProfile, "/merge/st_plan", QOS)  # noqa: F841 (a planner publishing volatile)
    log = ROOT / "log" / "test" / "incompatible_plan_writer.log"
    try:
        assert spin_until(ros, lambda: log.exists() and "plan_durability:=volatile" in log.read_text(), 30), \
            log.read_text() if log.exists() else "no log"
        assert sup.poll() is None
    finally:
        stop(sup, timeout=15)
