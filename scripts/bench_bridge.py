#!/usr/bin/env python3
"""Benchmark of the scenario core and the bridge: simulation steps/s and episodes/s in one process with the cheap
gap-seeking controller, and the lockstep tick round trip between two processes over DDS (median, p99).

    source scripts/env.sh && python scripts/bench_bridge.py [--episodes 200] [--ticks 2000]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test" / "graph"))


def in_process(episodes: int, traffic: str) -> dict:
    from gap_planner.gap_seeking import gap_seeking_jerk
    from sumo_bridge.simulation import MergeSimulation
    sim = MergeSimulation()
    sim.reset(traffic, 0)  # warm-up
    steps, step_time, outcomes = 0, 0.0, {}
    t0 = time.perf_counter()
    for seed in range(episodes):
        snap = sim.reset(traffic, seed)
        while True:
            j = gap_seeking_jerk(snap)
            ts = time.perf_counter()
            res = sim.step(j)
            step_time += time.perf_counter() - ts
            steps += 1
            snap = res.snapshot
            if res.done:
                outcomes[res.outcome.name.lower()] = outcomes.get(res.outcome.name.lower(), 0) + 1
                break
    wall = time.perf_counter() - t0
    sim.close()
    return {"episodes": episodes, "traffic": traffic, "episodes_per_s": episodes / wall, "steps_per_s": steps / wall,
            "sim_step_ms_mean": 1e3 * step_time / steps, "outcomes": outcomes}


def lockstep(ticks: int) -> dict:
    import rclpy
    from graph_helpers import call_service, spin_until, start_node, stop
    from merge_interfaces.msg import JerkCommand, WorldState
    from merge_interfaces.srv import ResetEpisode
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from gap_planner.gap_seeking import gap_seeking_jerk
    from merge_world.ros_io import msg_to_snapshot
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    proc = start_node("sumo_bridge", "sumo_bridge_node", {"command_deadline": 1.0},
                      params_file="config/sumo_bridge.param.yaml", log_name="bench_bridge")
    rclpy.init()
    node = rclpy.create_node("bench_client")
    arrivals: list[float] = []
    pub = node.create_publisher(JerkCommand, "/merge/jerk_command", qos)

    def on_world(msg):
        arrivals.append(time.perf_counter())
        pub.publish(JerkCommand(episode_id=msg.episode_id, tick=msg.tick,
                                jerk=float(gap_seeking_jerk(msg_to_snapshot(msg))), source="bench"))
    node.create_subscription(WorldState, "/merge/world_state", on_world, qos)
    reset = node.create_client(ResetEpisode, "/merge/reset")
    seed = 0
    periods = []
    while len(periods) < ticks:
        arrivals.clear()
        call_service(node, reset, ResetEpisode.Request(traffic_model="heavy", seed=seed))
        seed += 1
        n0 = 0
        spin_until(node, lambda: len(arrivals) > n0 and time.perf_counter() - arrivals[-1] > 0.5, timeout=60)
        periods += list(np.diff(arrivals[:-1]))  # within one episode: tick k received -> tick k+1 received
    node.destroy_node()
    rclpy.try_shutdown()
    stop(proc)
    p = np.array(periods[:ticks]) * 1e3
    return {"ticks": int(p.size), "round_trip_ms_median": float(np.median(p)), "round_trip_ms_p99": float(np.percentile(p, 99))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    core = in_process(a.episodes, a.traffic)
    print(f"in-process ({a.traffic}, gap-seeking controller, {a.episodes} episodes): "
          f"{core['episodes_per_s']:.1f} episodes/s, {core['steps_per_s']:.0f} steps/s, "
          f"sim step {core['sim_step_ms_mean']:.3f} ms mean; outcomes {core['outcomes']}")
    ls = lockstep(a.ticks)
    overhead = ls["round_trip_ms_median"] - core["sim_step_ms_mean"]
    print(f"lockstep tick round trip, bridge <-> client process over DDS ({ls['ticks']} ticks): "
          f"median {ls['round_trip_ms_median']:.2f} ms, p99 {ls['round_trip_ms_p99']:.2f} ms "
          f"(median minus the sim step: {overhead:.2f} ms of messaging overhead)")
    if a.json:
        a.json.write_text(json.dumps({"in_process": core, "lockstep": ls}, indent=2))


if __name__ == "__main__":
    main()
