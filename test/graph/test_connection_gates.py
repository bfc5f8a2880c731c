"""Nothing is lost to discovery at start-up: each node subscribes to the input that drives it only once its outputs
have readers (and, for the supervisor, its plan inputs writers), so the first message an upstream publishes after
seeing the node's subscription reaches the end of the chain behind it."""
from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from merge_interfaces.msg import JerkCommand, SpeedProfile, WorldState
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32

from graph_helpers import spin_until, start_node, stop, publish_route
from sumo_bridge.simulation import MergeSimulation
from merge_world.ros_io import answer_qos, snapshot_to_msg

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def world_state(tick: int = 0) -> WorldState:
    sim = MergeSimulation()
    msg = snapshot_to_msg(sim.reset("heavy", 3))
    sim.close()
    msg.episode_id, msg.tick = 21, tick
    return msg


def check_gate(ros, proc, pub, node_up, connect, first, arrived) -> None:
    """``pub`` (the node's trigger input) has no reader until ``connect()`` gives the node what it waits for; then
    ``first`` published at once must reach the far end (``arrived()``)."""
    try:
        assert spin_until(ros, node_up, 60), "the node did not start"
        spin_until(ros, lambda: False, 1.0)
        assert pub.get_subscription_count() == 0, "subscribed to its input before its outputs were connected"
        connect()
        assert spin_until(ros, lambda: pub.get_subscription_count() == 1, 30), "did not subscribe once connected"
        pub.publish(first)   # at once: both ends of the node's own links are matched already
        assert spin_until(ros, arrived, 20), "the first message after the node subscribed was lost"
        assert proc.poll() is None
    finally:
        stop(proc, timeout=15)


def test_relay_waits_for_its_reader(ros):
    relay = start_node("sumo_bridge", "fault_relay_node", {
        "input_topic": "/gate_test/in", "output_topic": "/gate_test/out", "type": "std_msgs/msg/Int32",
        "delay": 0.05}, log_name="gate_relay")
    got: list[int] = []
    check_gate(ros, relay, ros.create_publisher(Int32, "/gate_test/in", QOS),
               lambda: ros.count_publishers("/gate_test/out") > 0,
               lambda: ros.create_subscription(Int32, "/gate_test/out", lambda m: got.append(m.data), QOS),
               Int32(data=7), lambda: got == [7])


def test_planner_waits_for_a_reader_of_its_plan(ros):
    st = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml", log_name="gate_st")
    plans: list[int] = []
    check_gate(ros, st, ros.create_publisher(WorldState, "/merge/world_state", QOS),
               lambda: ros.count_publishers("/merge/st_plan") > 0,
               lambda: ros.create_subscription(SpeedProfile, "/merge/st_plan", lambda m: plans.append(m.tick), QOS),
               world_state(0), lambda: plans == [0])


def test_supervisor_waits_for_the_command_reader(ros):
    sup = start_node("merge_supervisor", "merge_supervisor_node", {"mode": "st", "input_deadline": 30.0},
                     params_file="package://merge_supervisor/config/merge_supervisor.param.yaml", log_name="gate_sup")
    plan_pub = ros.create_publisher(SpeedProfile, "/merge/st_plan", answer_qos())
    route_pub = publish_route(ros)  # noqa: F841 (latched: kept while the nodes run)
    commands: list[JerkCommand] = []
    plan = SpeedProfile(episode_id=21, tick=0, planner="st", feasible=True, jerk_command=0.5,
                        t=[0.0, 0.2], s=[0.0, 1.0], v=[5.0, 5.0], a=[0.0, 0.0], j=[0.0, 0.0])

    def arrived() -> bool:
        if not commands:
            plan_pub.publish(plan)   # the ST plan of tick 0 after its world state
            spin_until(ros, lambda: commands, 5)
        return [(c.tick, c.jerk) for c in commands] == [(0, 0.5)]
    check_gate(ros, sup, ros.create_publisher(WorldState, "/merge/world_state", QOS),
               lambda: ros.count_publishers("/merge/jerk_command") > 0 and plan_pub.get_subscription_count() > 0,
               lambda: ros.create_subscription(JerkCommand, "/merge/jerk_command", commands.append, QOS),
               world_state(0), arrived)


def test_planner_node_plans_once_before_it_subscribes(ros):
    """A planner's first call (lazy imports, JIT: 0.7 s for gap_planner) happens at start-up, not on tick 0."""
    from merge_world.planner_node import PlannerNode

    class CountingPlanner:
        calls = 0

        def plan(self, snap):
            CountingPlanner.calls += 1
            from gap_planner.planner import GapPlanner, GapPlannerConfig
            return GapPlanner(GapPlannerConfig()).plan(snap)

    from gap_planner.planner import GapPlannerConfig
    node = PlannerNode("gate_warmup", "counting", GapPlannerConfig, lambda cfg, vehicle: CountingPlanner())
    try:
        assert CountingPlanner.calls == 1
    finally:
        node.destroy_node()


def test_the_planners_health_says_what_it_waits_for_then_beats_ok(ros):
    """On /diagnostics (merge_world.ros_io.HealthReport): WARN naming what the node waits for, then, once it has a
    reader and subscribed, OK; a status every second whether or not anything changed."""
    seen: list[tuple[float, int, str]] = []

    def on_diagnostics(msg):   # the sender's stamps (its system clock): this process may be slow to read them
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        seen.extend((stamp, s.level, s.message) for s in msg.status
                    if s.hardware_id == "merge_stack" and s.name == "/health_st_planner")
    ros.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, QOS)
    # its own topics (remapped), so that no reader or writer of another test's is counted
    st = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml",
                    ros_args=["-r", "__node:=health_st_planner", "-r", "/merge/st_plan:=/health_test/st_plan",
                              "-r", "/merge/jerk_command:=/health_test/jerk_command",
                              "-r", "/merge/world_state:=/health_test/world_state"], log_name="health_st")
    try:
        assert spin_until(ros, lambda: len(seen) >= 2, 60), "no status from the planner"
        level, message = seen[-1][1:]
        assert level == DiagnosticStatus.WARN and message.startswith("waiting for a reader of /health_test/st_plan")
        assert "before subscribing to /health_test/world_state" in message
        assert 0.9 < seen[-1][0] - seen[-2][0] < 3.0          # the heartbeat: nothing changed, a status came
        ros.create_subscription(SpeedProfile, "/health_test/st_plan", lambda m: None, QOS)
        assert spin_until(ros, lambda: seen[-1][1:] == (DiagnosticStatus.OK, "running; 0 inputs dropped"), 10)
        assert st.poll() is None
    finally:
        stop(st, timeout=15)
