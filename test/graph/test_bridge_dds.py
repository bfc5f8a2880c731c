"""The bridge node in a lockstep exchange with a test node in this process, over DDS."""
from __future__ import annotations

import math

import pytest
from merge_interfaces.msg import EpisodeResult, JerkCommand, WorldState
from merge_interfaces.srv import ResetEpisode
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import ROOT, call_service, spin_until, start_node, stop
from gap_planner.gap_seeking import gap_seeking_jerk
from sumo_bridge.simulation import MergeSimulation
from merge_world.ros_io import answer_qos, msg_to_snapshot

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)



@pytest.fixture(scope="module")
def bridge(ros):
    proc = start_node("sumo_bridge", "sumo_bridge_node", {"command_deadline": 1.0},  # generous: the machine is loaded
                      params_file="package://sumo_bridge/config/sumo_bridge.param.yaml", log_name="bridge_dds")
    yield proc
    assert stop(proc) == 0, "bridge did not shut down cleanly"


class Client:
    """A planner stand-in: answers every world state; `policy(msg)` returns a jerk or None (stay silent)."""

    def __init__(self, node, policy):
        self.node, self.policy = node, policy
        self.states: list[WorldState] = []
        self.results: list[EpisodeResult] = []
        self.pub = node.create_publisher(JerkCommand, "/merge/jerk_command", answer_qos())
        self.subs = [node.create_subscription(WorldState, "/merge/world_state", self.on_world, QOS),
                     node.create_subscription(EpisodeResult, "/merge/episode_result", self.results.append, QOS)]
        self.reset = node.create_client(ResetEpisode, "/merge/reset")

    def on_world(self, msg: WorldState) -> None:
        self.states.append(msg)
        out = self.policy(msg)
        for jerk, tick in ([out] if isinstance(out, tuple) else [(out, msg.tick)] if out is not None else []):
            self.pub.publish(JerkCommand(episode_id=msg.episode_id, tick=tick, jerk=jerk, source="test"))

    def close(self):
        for s in self.subs:
            self.node.destroy_subscription(s)
        self.node.destroy_publisher(self.pub)
        self.node.destroy_client(self.reset)


def gap_policy(msg):
    return float(gap_seeking_jerk(msg_to_snapshot(msg)))


def test_lockstep_episode_matches_in_process_run(ros, bridge):
    client = Client(ros, gap_policy)
    try:
        resp = call_service(ros, client.reset, ResetEpisode.Request(traffic_model="medium", seed=11))
        assert resp.success, resp.message
        assert spin_until(ros, lambda: client.results, timeout=60), "no episode result"
    finally:
        client.close()
    res = client.results[0]
    assert res.fallback_commands == 0 and res.rejected_commands == 0
    # ticks arrive in order, one state per tick
    ticks = [m.tick for m in client.states if m.episode_id == resp.episode_id]
    assert ticks == list(range(len(ticks)))
    # stamped on one clock, a tick (0.2 s) apart to the nanosecond; the result at the tick after the last state
    stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in client.states
              if m.episode_id == resp.episode_id] + [res.header.stamp.sec * 10 ** 9 + res.header.stamp.nanosec]
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {200_000_000}
    # the same seed and controller in one process give the same outcome, tick for tick
    sim = MergeSimulation()
    snap = sim.reset("medium", 11)
    while True:
        step = sim.step(gap_seeking_jerk(snap))
        snap = step.snapshot
        if step.done:
            break
    m = sim.metrics
    sim.close()
    assert res.outcome == int(m.outcome) and res.ticks == m.ticks
    assert res.mean_abs_jerk == pytest.approx(m.mean_abs_jerk, abs=1e-12)
    assert (math.isnan(res.time_to_merge) and math.isnan(m.time_to_merge)) or res.time_to_merge == m.time_to_merge


def test_bad_commands_are_rejected_and_the_bridge_keeps_running(ros, bridge):
    def policy(msg):
        if msg.tick == 1:
            return (math.nan, msg.tick)          # NaN: rejected, then silence -> deadline fallback
        if msg.tick == 2:
            return (0.0, msg.tick + 5)           # wrong tick: rejected -> deadline fallback
        if msg.tick == 3:
            return None                          # silence -> deadline fallback
        return gap_policy(msg)
    client = Client(ros, policy)
    try:
        bad = call_service(ros, client.reset, ResetEpisode.Request(traffic_model="no_such_model", seed=1))
        assert not bad.success and "no_such_model" in bad.message
        resp = call_service(ros, client.reset, ResetEpisode.Request(traffic_model="low", seed=3))
        assert resp.success
        assert spin_until(ros, lambda: client.results, timeout=90), "no episode result"
    finally:
        client.close()
    res = client.results[0]
    assert res.rejected_commands == 2
    assert res.fallback_commands == 3
    # every tick by what drove it: the client's commands (no reason given: their source) and the 3 fallbacks
    assert dict(zip(res.command_reasons, res.command_reason_counts)) == {"test": res.ticks - 3, "bridge_fallback": 3}
    assert bridge.poll() is None


def test_unknown_parameter_stops_start_up_with_its_name(ros):
    proc = start_node("sumo_bridge", "sumo_bridge_node", {"no_such_param": 1.0}, log_name="bridge_badparam")
    assert proc.wait(timeout=30) == 2
    log = (proc.args and open(__import__("graph_helpers").ROOT / "log" / "test" / "bridge_badparam.log").read())
    assert "no_such_param" in log


def test_unknown_traffic_model_parameter_is_named(ros):
    proc = start_node("sumo_bridge", "sumo_bridge_node", {"traffic_model": "rush_hour"}, log_name="bridge_badtm")
    assert proc.wait(timeout=30) == 2
    log = (ROOT / "log" / "test" / "bridge_badtm.log").read_text()
    assert "rush_hour" in log


def test_a_bridge_whose_graph_never_connects_runs_no_episode_and_exits_with_an_error(ros):
    """No controller within start_timeout: an episode would be all fallback commands, so the bridge runs none and
    ends with exit code 1, naming what it waited for."""
    proc = start_node("sumo_bridge", "sumo_bridge_node", {"traffic_model": "heavy", "seed": 2, "episodes": 1,
                                                          "min_subscribers": 2, "start_timeout": 2.0},
                      log_name="bridge_no_graph")
    try:
        assert proc.wait(timeout=60) == 1
    finally:
        stop(proc)
    log = (ROOT / "log" / "test" / "bridge_no_graph.log").read_text()
    assert "the graph was not connected within start_timeout (2.0 s): 0 writer(s) of" in log
    assert "of 2 readers of" in log and "no episode run" in log
    assert "episode 0 seed 2" not in log


@pytest.mark.parametrize("executor", [pytest.param("single", marks=pytest.mark.slow), "events"])
def test_both_executors_run_an_episode_and_exit(ros, monkeypatch, executor):
    """MERGE_ROS_EXECUTOR picks the executor: each one closes the loop and ends the process when the episodes are
    done (exit code 0); an unknown name stops start-up naming it."""
    monkeypatch.setenv("MERGE_ROS_EXECUTOR", executor)
    proc = start_node("sumo_bridge", "sumo_bridge_node", {"traffic_model": "heavy", "seed": 2, "episodes": 1,
                                                          "min_subscribers": 0}, log_name=f"bridge_{executor}")
    ctl = start_node("gap_planner", "gap_seeking_node", log_name=f"gap_{executor}")
    try:
        assert proc.wait(timeout=90) == 0
    finally:
        stop(ctl)
        stop(proc)
    assert "all episodes done" in (ROOT / "log" / "test" / f"bridge_{executor}.log").read_text()


def test_unknown_executor_is_named(ros, monkeypatch):
    monkeypatch.setenv("MERGE_ROS_EXECUTOR", "multi")
    proc = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml",
                      log_name="st_bad_executor")
    assert proc.wait(timeout=60) == 2
    assert "MERGE_ROS_EXECUTOR must be 'single' or 'events', got 'multi'" in \
        (ROOT / "log" / "test" / "st_bad_executor.log").read_text()
