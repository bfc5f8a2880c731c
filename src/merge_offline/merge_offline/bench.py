"""One benchmark for the whole stack, printed in one run:

  ST plan time (median, p99), Algorithm 1 decision time (median, p99), episodes/s per agent in-process, the graph's
  lockstep tick latency with the combined agent (median, p99), what recording adds to it (the same episodes with
  the recorder paused and recording: scripts/bench_recording.py), the graph before / after the latency work
  (GRAPH_VARIANTS: executor, terminal-state plan), evaluation scaling from 1 to 2 workers, training steps/s, peak
  memory; with --compare OLD.json the ratio of each figure to an earlier run.

    source scripts/env.sh && python scripts/bench.py --json runs/bench.json [--compare runs/bench-old.json]

The RL policy is the shipped models/heavy artefact (or --model). Timings are wall clock on a shared 2-core machine:
compare figures as ratios within one run or between runs on the same machine.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np



def pct(x) -> dict:
    x = np.asarray(x, dtype=float) * 1e3
    return {"median_ms": float(np.median(x)), "p99_ms": float(np.percentile(x, 99)), "n": int(x.size)}


def bench_planning(instances, model_dir) -> dict:
    from merge_offline.agents import make_agent
    from merge_supervisor.algorithm1 import decide
    from st_planner.planner import STPlanner
    planner = STPlanner()
    combined = make_agent("combined", model_dir=model_dir)
    for _, snap in instances[:30]:
        planner.plan(snap)
        decide(snap, combined.policy, combined.planner.plan, combined.cfg)
    st_t, a1_t, rules = [], [], {}
    for _, snap in instances:
        t = time.perf_counter()
        planner.plan(snap)
        st_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        d = decide(snap, combined.policy, combined.planner.plan, combined.cfg)
        a1_t.append(time.perf_counter() - t)
        rules[d.rule] = rules.get(d.rule, 0) + 1
    return {"st_plan": pct(st_t), "algorithm1": {**pct(a1_t), "rules": rules}}


def bench_episodes(model_dir, episodes: int) -> dict:
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    sim = MergeSimulation()
    out = {}
    for name in ("gap_seeking", "st", "rl", "combined"):
        agent = make_agent(name, model_dir=model_dir)
        run_episode(sim, agent, "heavy", 0)
        t = time.perf_counter()
        ticks = sum(run_episode(sim, agent, "heavy", s)["ticks"] for s in range(1, episodes + 1))
        wall = time.perf_counter() - t
        out[name] = {"episodes_per_s": episodes / wall, "ticks_per_s": ticks / wall}
    sim.close()
    return out


def graph_tick_periods(model_dir, episodes: int, record: Path | None, extra: list[str] = (),
                       env_extra: dict | None = None, alongside=None) -> tuple[list[float], str]:
    """Run the combined graph and time consecutive /clock messages: one full tick round trip each
    (bridge -> st_planner + ddpg_policy -> supervisor (+ PlanFromState) -> bridge -> sim step). /clock, not the
    world state, so the observer does not count among the subscribers the bridge waits for. ``alongside``: a
    function that starts a process beside the run (a live-view client), given the run's environment; it is stopped
    when the run ends."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from merge_world.ros_io import claim_domain_id
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID") or str(claim_domain_id()), **(env_extra or {}))
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    rclpy.init(args=[])
    node = rclpy.create_node("bench_observer")
    arrivals: list[float] = []
    node.create_subscription(Clock, "/clock", lambda m: arrivals.append(time.perf_counter()),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    rec = ["--record", str(record)] if record else ["--no-record"]
    proc = subprocess.Popen([sys.executable, "-m", "merge_launch.run", "--agent", "combined",
                             "--episodes", str(episodes), "--seed", "0", "--traffic", "heavy", *rec,
                             "--param", f"ddpg_policy:model_dir:={model_dir}", *extra], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    companion = alongside(env) if alongside else None
    while proc.poll() is None:
        rclpy.spin_once(node, timeout_sec=0.05)
    out = proc.stdout.read()
    if companion is not None:
        companion.terminate()
        companion.wait(timeout=30)
    node.destroy_node()
    rclpy.try_shutdown()
    summary = [ln for ln in out.splitlines() if "fallback / rejected" in ln]
    return [b - a for a, b in zip(arrivals, arrivals[1:])], summary[-1].strip() if summary else out[-500:]


def bench_graph(model_dir, episodes: int, rounds: int) -> dict:
    """Tick round trip of the default graph, ``rounds`` runs of ``episodes`` episodes (pooled)."""
    plain: list[float] = []
    summary = ""
    for _ in range(rounds):
        periods, summary = graph_tick_periods(model_dir, episodes, None)
        plain += periods
    return {"tick_round_trip": pct(plain), "graph_summary": summary,
            "executor": os.environ.get("MERGE_ROS_EXECUTOR", "events")}


def bench_recording(model_dir, pairs: int) -> dict:
    """What recording adds: scripts/bench_recording.py's paired episodes (the same seeds with the recorder paused
    and recording, in one graph)."""
    from merge_launch import bench_recording as br
    res = br.measure(pairs, "heavy", model_dir)
    res["report"] = br.report(res)
    return res


# the graph before and after the latency work: rclpy's SingleThreadedExecutor with the terminal-state plan over
# PlanFromState, against the defaults (EventsExecutor, terminal plan in the supervisor)
GRAPH_VARIANTS = {
    "single+service": (["--param", "supervisor:terminal_plan:=service"], {"MERGE_ROS_EXECUTOR": "single"}),
    "events+local": ([], {"MERGE_ROS_EXECUTOR": "events"}),
}


def bench_graph_variants(model_dir, episodes: int, rounds: int) -> dict:
    """Tick round trip of each GRAPH_VARIANTS entry, alternating ``rounds`` times (pooled medians, one run)."""
    ticks: dict[str, list[float]] = {k: [] for k in GRAPH_VARIANTS}
    for _ in range(rounds):
        for name, (extra, env) in GRAPH_VARIANTS.items():
            ticks[name] += graph_tick_periods(model_dir, episodes, None, extra, env)[0]
    out = {name: pct(t) for name, t in ticks.items()}
    first, last = (out[k]["median_ms"] for k in GRAPH_VARIANTS)
    out["median_ratio_new_to_old"] = last / first
    return out


def bench_scaling(episodes: int, rounds: int) -> dict:
    """Evaluation throughput of the ST agent from 1 to 2 worker processes, start-up included (fork from the
    evaluation's forkserver, SUMO, planner warm-up): efficiency = t(1 process) / (2 t(2 processes)), from the median
    walls of ``rounds`` alternated runs (this machine's speed drifts between runs a minute apart). Also the
    in-process run (--workers 1, no process start-up) against 2 processes. Meaningful only on an otherwise idle
    machine."""
    from merge_offline.evaluation import evaluate
    evaluate("st", "heavy", 2, 0, 2)   # starts the forkserver (imports, once a process): no timed run pays for it
    walls: dict[str, list[float]] = {"in_process": [], "1_worker": [], "2_workers": []}
    for _ in range(rounds):
        for name, workers, in_process in (("in_process", 1, True), ("1_worker", 1, False), ("2_workers", 2, False)):
            t = time.perf_counter()
            evaluate("st", "heavy", episodes, 0, workers, in_process=in_process)
            walls[name].append(time.perf_counter() - t)
    med = {k: float(np.median(v)) for k, v in walls.items()}
    return {"episodes": episodes, "rounds": rounds, "walls_s": walls, "wall_in_process_s": med["in_process"],
            "wall_1_worker_s": med["1_worker"], "wall_2_workers_s": med["2_workers"],
            "efficiency_1_to_2": med["1_worker"] / (2 * med["2_workers"]),
            "efficiency_1_to_2_per_round": [a / (2 * b) for a, b in zip(walls["1_worker"], walls["2_workers"])],
            "efficiency_in_process_to_2": med["in_process"] / (2 * med["2_workers"])}


def bench_training(steps: int) -> dict:
    from merge_offline.train_config import load_train_config
    from merge_offline.training import build_model, make_env
    cfg = load_train_config(overrides={"learning_starts": 200, "total_steps": steps + 200})
    model = build_model(cfg, make_env(cfg))
    model.learn(total_timesteps=200)
    t = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return {"ddpg_steps_per_s": steps / (time.perf_counter() - t)}


def flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = float(v)
    return out


def main(argv=None) -> int:
    from .agents import default_model_dir
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", type=int, default=500, help="planning instances for the ST / Algorithm 1 timings")
    ap.add_argument("--episodes", type=int, default=10, help="episodes per agent for episodes/s")
    ap.add_argument("--graph-episodes", type=int, default=2, help="episodes per graph run")
    ap.add_argument("--graph-rounds", type=int, default=2, help="graph runs for the tick round trip")
    ap.add_argument("--recording-pairs", type=int, default=20,
                    help="episode pairs (paused / recording) for the recording overhead")
    ap.add_argument("--train-steps", type=int, default=1000)
    ap.add_argument("--scaling-episodes", type=int, default=200, help="ST episodes for the 1 vs 2 worker scaling")
    ap.add_argument("--scaling-rounds", type=int, default=3, help="alternated 1 / 2 worker runs (median walls)")
    ap.add_argument("--model", type=Path, default=None, help="RL artefact folder (default: the shipped heavy model)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--compare", type=Path, help="an earlier --json output: print each figure's ratio to it")
    a = ap.parse_args(argv)
    a.model = a.model or default_model_dir("heavy")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch
    torch.set_num_threads(1)
    from .bench_st import record_instances
    if not (a.model / "actor.pt").is_file():
        sys.exit(f"no RL artefact at {a.model} (train one or pass --model)")
    res: dict = {"machine": {"cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]}}
    instances = record_instances(-(-a.instances // 5), 0)
    res.update(bench_planning(instances, a.model))
    print(f"ST plan             median {res['st_plan']['median_ms']:.3f} ms  p99 {res['st_plan']['p99_ms']:.3f} ms "
          f"({res['st_plan']['n']} instances, all five traffic models)")
    print(f"Algorithm 1 decide  median {res['algorithm1']['median_ms']:.3f} ms  p99 {res['algorithm1']['p99_ms']:.3f} ms "
          f"(rules {res['algorithm1']['rules']})")
    res["episodes"] = bench_episodes(a.model, a.episodes)
    print("episodes/s in-process (heavy): " + ", ".join(f"{k} {v['episodes_per_s']:.2f}"
                                                         for k, v in res["episodes"].items()))
    res["graph"] = bench_graph(a.model, a.graph_episodes, a.graph_rounds)
    g = res["graph"]["tick_round_trip"]
    print(f"graph tick (combined, {res['graph']['executor']} executor) median {g['median_ms']:.2f} ms  p99 {g['p99_ms']:.2f} ms over {g['n']} ticks; "
          f"{res['graph']['graph_summary']}")
    res["recording"] = bench_recording(a.model, a.recording_pairs)
    print("recording (paired episodes, scripts/bench_recording.py):\n  " + res["recording"]["report"].replace("\n", "\n  "))
    res["graph_variants"] = gv = bench_graph_variants(a.model, a.graph_episodes, a.graph_rounds)
    print("graph tick by variant: " + ", ".join(f"{k} median {gv[k]['median_ms']:.2f} ms p99 {gv[k]['p99_ms']:.2f} ms"
                                                 for k in GRAPH_VARIANTS)
          + f": new / old median {gv['median_ratio_new_to_old']:.2f}")
    res["scaling"] = bench_scaling(a.scaling_episodes, a.scaling_rounds)
    sc = res["scaling"]
    print(f"evaluation scaling  {sc['episodes']} ST episodes, median of {sc['rounds']} rounds: 1 worker process "
          f"{sc['wall_1_worker_s']:.1f} s, 2 {sc['wall_2_workers_s']:.1f} s: efficiency "
          f"{100 * sc['efficiency_1_to_2']:.0f}% (per round: "
          + ", ".join(f"{100 * e:.0f}%" for e in sc["efficiency_1_to_2_per_round"])
          + f"; in this process {sc['wall_in_process_s']:.1f} s: {100 * sc['efficiency_in_process_to_2']:.0f}%)")
    res["training"] = bench_training(a.train_steps)
    print(f"training            {res['training']['ddpg_steps_per_s']:.0f} DDPG steps/s (SB3, one thread)")
    res["peak_rss_mb"] = {"self": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                          "children": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}
    print(f"peak memory         {res['peak_rss_mb']['self']:.0f} MB (this process), "
          f"{res['peak_rss_mb']['children']:.0f} MB (largest node process)")
    if a.compare:
        old = flatten(json.loads(a.compare.read_text()))
        new = flatten(res)
        print(f"ratios to {a.compare} (new / old):")
        for k in sorted(new):
            if k in old and old[k] and not k.endswith(".n") and not k.startswith(("machine", "algorithm1.rules")):
                print(f"  {k:40s} {new[k] / old[k]:6.2f}")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        from merge_world.provenance import provenance
        a.json.write_text(json.dumps({**provenance(), **res}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
