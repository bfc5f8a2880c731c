"""The nodes in someone else's stack: st_planner, ddpg_policy and the supervisor run from the install space in a
process environment where SUMO cannot be imported (libsumo, sumo, sumolib, traci and our sumo_bridge all raise
ImportError), with no checkout config/ reachable (working directory elsewhere, no MERGE_ROOT) and no parameter file
but the installed ones. A scene publisher that is not the bridge feeds them the route (latched) and a recorded
episode's world states, and every tick's command and rule must equal the recorded run's."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from merge_launch.processes import die_with_launcher
from graph_helpers import node_exe, stop

pytestmark = pytest.mark.graph

BLOCKED = ("libsumo", "sumo", "sumolib", "traci", "sumo_bridge")
SITECUSTOMIZE = f'''
"""Installed by test_foreign_stack: this process has no simulator."""
import importlib.abc
import sys

BLOCKED = {BLOCKED!r}


class _NoSimulator(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"{{name}}: not installed in this stack", name=name)
        return None


sys.meta_path.insert(0, _NoSimulator())
'''


def recorded_episode(traffic: str, seed: int):
    """The route and every tick's (world state, command, rule) of one in-process combined episode, shipped model."""
    from merge_offline.agents import make_agent
    from merge_supervisor.algorithm1 import decide
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation

    class Recording:
        name = "combined"

        def __init__(self):
            self.agent, self.ticks = make_agent("combined", trained_on=traffic), []

        def reset(self):
            pass

        def act(self, snap):
            a = self.agent
            d = decide(snap, a.policy, a.planner.plan, a.cfg, a.vehicle)
            self.ticks.append((snap, d.jerk, d.rule))
            return d.jerk

    sim = MergeSimulation()
    rec = Recording()
    try:
        result = run_episode(sim, rec, traffic, seed, episode_id=1)
        route = sim.route()
    finally:
        sim.close()
    return route, rec.ticks, result


@pytest.fixture
def foreign_env(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    env = {k: v for k, v in os.environ.items() if k not in ("MERGE_ROOT", "SUMO_HOME", "MERGE_CACHE_DIR")}
    env["PYTHONPATH"] = str(site) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    work = tmp_path / "elsewhere"
    work.mkdir()
    return env, work


def test_the_environment_has_no_simulator(foreign_env):
    env, work = foreign_env
    for mod in BLOCKED:
        proc = subprocess.run([sys.executable, "-c", f"import {mod}"], env=env, cwd=work, capture_output=True,
                              text=True)
        assert proc.returncode != 0 and "not installed in this stack" in proc.stderr, (mod, proc.stderr[-500:])
    proc = subprocess.run([sys.executable, "-c", "import merge_supervisor.node, ddpg_policy.node, st_planner.node"],
                          env=env, cwd=work, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_nodes_answer_a_foreign_source_like_the_recorded_run(ros, foreign_env):
    from ament_index_python.packages import get_package_share_directory as share
    from merge_interfaces.msg import EgoRoute, JerkCommand, MergeDecision, WorldState
    from merge_world.ros_io import ROUTE_QOS, route_to_msg, snapshot_to_msg

    env, work = foreign_env
    route, ticks, result = recorded_episode("heavy", 0)
    assert result["outcome"] == "merged" and len(ticks) == result["ticks"]

    def node(pkg, exe, params_file, *overrides):
        cmd = [node_exe(pkg, exe), "--ros-args", "--params-file", os.path.join(share(pkg), "config", params_file)]
        for o in overrides:
            cmd += ["-p", o]
        return subprocess.Popen(cmd, cwd=work, env=env, stdout=open(work / f"{exe}.log", "w"),
                                stderr=subprocess.STDOUT, preexec_fn=die_with_launcher)

    procs = [node("st_planner", "st_planner_node", "st_planner.param.yaml"),
             node("ddpg_policy", "ddpg_policy_node", "ddpg_policy.param.yaml"),   # the shipped heavy model
             # a generous deadline: this test is about equal answers, not timing on a loaded machine
             node("merge_supervisor", "merge_supervisor_node", "merge_supervisor.param.yaml",
                  "input_deadline:=5.0")]
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    route_pub = ros.create_publisher(EgoRoute, "/merge/route", ROUTE_QOS)
    world_pub = ros.create_publisher(WorldState, "/merge/world_state", qos)
    commands, decisions = {}, {}
    subs = [ros.create_subscription(JerkCommand, "/merge/jerk_command",
                                    lambda m: commands.__setitem__(m.tick, m), qos),
            ros.create_subscription(MergeDecision, "/merge/decision",
                                    lambda m: decisions.__setitem__(m.tick, m), qos)]
    try:
        route_pub.publish(route_to_msg(route.path, route.merge_s, route.goal_s))
        end = time.monotonic() + 120
        while world_pub.get_subscription_count() < 3 and time.monotonic() < end:
            assert all(p.poll() is None for p in procs), "a node exited: " + "; ".join(
                (work / f).read_text()[-1500:] for f in ("st_planner_node.log", "ddpg_policy_node.log",
                                                         "merge_supervisor_node.log"))
            rclpy.spin_once(ros, timeout_sec=0.05)
        assert world_pub.get_subscription_count() == 3, "the nodes did not all subscribe to the world state"
        time.sleep(0.5)   # the rest of discovery (the bridge's start_delay)
        for snap, jerk, rule in ticks:
            world_pub.publish(snapshot_to_msg(snap))
            end = time.monotonic() + 15
            while (snap.tick not in commands or snap.tick not in decisions) and time.monotonic() < end:
                rclpy.spin_once(ros, timeout_sec=0.01)
            assert snap.tick in commands, f"no command for tick {snap.tick}"
            assert decisions[snap.tick].rule == rule, f"tick {snap.tick}: rule {decisions[snap.tick].rule} != {rule}"
            assert commands[snap.tick].jerk == pytest.approx(jerk, abs=1e-9), f"tick {snap.tick}"
    finally:
        for s in subs:
            ros.destroy_subscription(s)
        ros.destroy_publisher(world_pub)
        ros.destroy_publisher(route_pub)
        codes = [stop(p) for p in procs]
    assert len(commands) == len(ticks)
    assert codes == [0, 0, 0], codes
