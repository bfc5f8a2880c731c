"""An injector on the graph's own ROS domain sends every class of bad message during a run: world states with
ticks ahead, behind and repeated, NaN, 10,000 vehicles, a flood of repeats, and a consistent fake stream of valid
world states (ticks k + 1000 and k + 1001 after every real k, which confirms itself); empty, mismatched and too short
plans; a plan with a huge jerk_command. Every node survives, and the episodes' outcomes, ticks and jerks equal the
same seeds' run without the injector (the in-process agent, which the graph equals). The nodes follow the fake stream
beside the real one and the supervisor decides both, each with its own per-stream state (the switch's estimate, the
liveness lag, kept with the stream by merge_world.guard.TickSequence); the bridge rejects the fake ticks' commands.
Quick: the product's agent, generous deadlines and a 200 msg/s flood; --full: the paper's combined agent too, and the
default deadlines and 1000 msg/s. Only authenticated writers (DDS security, which the wheels lack) rule such a writer
out (docs/hardening.md)."""
from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import time

import pytest
import rclpy
from merge_interfaces.msg import SpeedProfile, VehicleState, WorldState
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import ROOT
from merge_world.ros_io import answer_qos

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
TRAFFIC, SEED, EPISODES = "heavy", 7, 2


class Injector:
    """Answers every real world state with a burst of bad copies and bad plans, and floods repeats in between."""

    def __init__(self, node, crowd_every: int = 1):
        self.node, self.last, self.sent, self.crowd_every, self.answered = node, None, 0, crowd_every, 0
        self.ghosts = [VehicleState(id=f"ghost{i}", x=float(i), s=float(i), length=5.0, speed=10.0)
                       for i in range(10_000)]
        self.world = node.create_publisher(WorldState, "/merge/world_state", QOS)
        # the answers' QoS (transient local): what the supervisor's plan inputs request
        self.plans = [node.create_publisher(SpeedProfile, t, answer_qos()) for t in ("/merge/st_plan", "/merge/rl_plan")]
        self.sub = node.create_subscription(WorldState, "/merge/world_state", self.on_world, QOS)

    def matched(self) -> bool:
        """Its writers matched the nodes' readers (discovery is not symmetric: the bridge waits for this injector's
        reader, not for its writers): what it sends before is lost, and would test nothing."""
        return self.world.get_subscription_count() >= 3 and all(p.get_subscription_count() >= 1 for p in self.plans)

    def on_world(self, w: WorldState) -> None:
        if not self.matched():
            return
        if w.header.frame_id == "injected" or (self.last is not None and (w.episode_id, w.tick) ==
                                               (self.last.episode_id, self.last.tick)):
            return   # one of ours (the nodes do not look at frame_id: to them they are the bridge's)
        self.last = copy.deepcopy(w)
        self.last.header.frame_id = "injected"
        ahead, behind, nan, crowd = (copy.deepcopy(self.last) for _ in range(4))
        ahead.tick = 4 * w.tick + 50   # far ahead, and never the tick after an earlier injected one
        behind.tick = max(0, w.tick - 1)
        nan.tick = crowd.tick = w.tick + 1   # the real next tick: read, not a mere repeat (which goes unread)
        nan.ego.speed = math.nan
        crowd.vehicles = self.ghosts
        fake = [copy.deepcopy(self.last) for _ in range(2)]
        for i, m in enumerate(fake):
            m.tick = w.tick + 1000 + i
        self.answered += 1
        crowds = [crowd] if self.answered % self.crowd_every == 1 or self.crowd_every == 1 else []
        for m in (ahead, behind, nan, *crowds, *fake):
            self.world.publish(m)
        empty = SpeedProfile(episode_id=w.episode_id, tick=w.tick, planner="x", feasible=True)
        mismatched = SpeedProfile(episode_id=w.episode_id, tick=w.tick, planner="x", feasible=True,
                                  t=[0.0, 0.2, 0.4], s=[0.0, 1.0], v=[1.0] * 3, a=[0.0] * 3, j=[0.0] * 3)
        short = SpeedProfile(episode_id=w.episode_id, tick=w.tick, planner="x", feasible=True,
                             t=[0.0], s=[w.ego.s], v=[10.0], a=[0.0], j=[0.0])
        huge = SpeedProfile(episode_id=w.episode_id, tick=w.tick, planner="x", feasible=True, jerk_command=5e6,
                            t=[0.2 * i for i in range(6)], s=[w.ego.s + 2.0 * i for i in range(6)],
                            v=[10.0] * 6, a=[0.0] * 6, j=[0.0] + [5e6] * 5)
        for pub in self.plans:
            for m in (empty, mismatched, short, huge):
                pub.publish(m)
        self.sent += 12

    def flood(self) -> None:
        if self.last is not None:
            self.world.publish(self.last)   # a repeat of the current tick
            self.sent += 1


SUPERVISOR = {"combined": "supervisor", "product": "supervisor_liveness"}   # the agent's supervisor in graph.yaml


def in_process_results(agent_name: str):
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    sim, agent = MergeSimulation(), make_agent(agent_name, trained_on=TRAFFIC)
    try:
        return [run_episode(sim, agent, TRAFFIC, s) for s in range(SEED, SEED + EPISODES)]
    finally:
        sim.close()


@pytest.mark.parametrize("agent", ["product", pytest.param("combined", marks=pytest.mark.slow)])
@pytest.mark.parametrize("rate, crowd_every, generous", [
    pytest.param(200, 5, True),                              # the 0.7 MB crowd state every 5th tick
    pytest.param(1000, 1, False, marks=pytest.mark.slow),    # the default deadlines
])
def test_no_injected_message_changes_an_episode(ros, tmp_path, agent, rate, crowd_every, generous):
    out = tmp_path / "run.json"
    deadlines = ["--deadline", "5.0", "--param", f"{SUPERVISOR[agent]}:input_deadline:=3.0"] if generous else []
    run = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", agent,
                            "--traffic", TRAFFIC, "--episodes", str(EPISODES), "--seed", str(SEED), "--no-record",
                            "--json", str(out), "--timeout", "120", *deadlines,
                            # the injector reads the world state too: the bridge waits for it and the three nodes,
                            # so that each node's first tick is the bridge's (nodes trust the first tick they see;
                            # merge_world.guard.TickSequence)
                            "--param", "sumo_bridge:min_subscribers:=4"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    inj = Injector(ros, crowd_every)
    period, next_flood = 1.0 / rate, time.monotonic()
    try:
        while run.poll() is None:
            rclpy.spin_once(ros, timeout_sec=0.0005)
            now = time.monotonic()
            if now >= next_flood:
                inj.flood()
                next_flood = max(next_flood + period, now - 0.05)
        log = run.stdout.read()
    finally:
        if run.poll() is None:
            run.kill()
        ros.destroy_subscription(inj.sub)
    assert run.returncode == 0, log[-4000:]
    assert inj.sent > 500, f"the injector sent only {inj.sent} messages"
    graph = json.loads(out.read_text())
    reference = in_process_results(agent)
    for g, l in zip(graph["episodes"], reference, strict=True):
        why = {k: g.get(k) for k in ("fallback_commands", "rejected_commands", "rules")}   # what moved it, if it moved
        assert (g["seed"], g["outcome"], g["ticks"]) == (l["seed"], l["outcome"], l["ticks"]), \
            f"{why}\nin process: {l.get('rules')}\ndropped: {graph['summary'].get('dropped_inputs')}\n{log[-6000:]}"
        assert g["mean_abs_jerk"] == pytest.approx(l["mean_abs_jerk"], abs=1e-9)
        assert g["fallback_commands"] == 0 and g["rejected_commands"] > 0, g   # the fake ticks' commands
    dropped = graph["summary"]["dropped_inputs"]
    for reason in ("st_planner/unconfirmed_jump", "st_planner/backwards", "st_planner/non_finite",
                   "st_planner/too_many_vehicles", "st_planner/repeated", "merge_supervisor/too_short",
                   "merge_supervisor/malformed", "merge_supervisor/out_of_range", "ddpg_policy/repeated"):
        assert dropped.get(reason, 0) > 0, (reason, dropped)
