"""Benchmark of the scenario core and the bridge: simulation steps/s and episodes/s in one process with the cheap
gap-seeking controller, and the lockstep tick round trip between two processes over DDS (median, p99).

    source scripts/env.sh && python scripts/bench_bridge.py [--episodes 200] [--ticks 2000]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np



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


def spin_until(node, predicate, timeout: float) -> bool:
    import rclpy
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        rclpy.spin_once(node, timeout_sec=0.02)
    return predicate()


def call_service(node, client, request, timeout: float = 10.0):
    if not client.wait_for_service(timeout_sec=timeout):
        raise SystemExit(f"bench_bridge: service {client.srv_name} not available")
    fut = client.call_async(request)
    if not spin_until(node, fut.done, timeout):
        raise SystemExit(f"bench_bridge: service {client.srv_name} did not answer")
    return fut.result()


def lockstep(ticks: int) -> dict:
    import rclpy
    from .description import load_graph
    from .processes import Processes, node_command
    from merge_interfaces.msg import JerkCommand, WorldState
    from merge_interfaces.srv import ResetEpisode
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from gap_planner.gap_seeking import gap_seeking_jerk
    from merge_world.ros_io import answer_qos, msg_to_snapshot
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    procs = Processes(Path(os.environ.get("MERGE_LOG_DIR") or Path.cwd() / "log") / "bench")
    procs.start("sumo_bridge", node_command(load_graph(), "sumo_bridge", ["command_deadline:=1.0"]))
    rclpy.init()
    node = rclpy.create_node("bench_client")
    arrivals: list[float] = []
    pub = node.create_publisher(JerkCommand, "/merge/jerk_command", answer_qos())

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
    procs.stop()
    p = np.array(periods[:ticks]) * 1e3
    return {"ticks": int(p.size), "round_trip_ms_median": float(np.median(p)), "round_trip_ms_p99": float(np.percentile(p, 99))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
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
        from merge_world.provenance import provenance
        a.json.write_text(json.dumps({**provenance(), "in_process": core, "lockstep": ls}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
