"""ST planner speed: time plan() (prediction + DP + QP) on planning instances recorded from closed-loop ST episodes
in all five traffic models, pinned to one core. Prints median / p99 / max and the breakdown by plan source.

    source scripts/env.sh && python scripts/bench_st.py [--instances 1000] [--json PATH]
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from merge_world.cli import at_least

MODELS = ("heavy", "medium", "low", "moderate", "fast")


def record_instances(per_model: int, seed: int) -> list:
    """World snapshots met by the ST agent itself, every third tick, until per_model per traffic model."""
    from st_planner.planner import STPlanner
    from sumo_bridge.simulation import MergeSimulation
    sim, planner = MergeSimulation(), STPlanner()
    out = []
    for m_i, model in enumerate(MODELS):
        got, ep = 0, 0
        while got < per_model:
            snap = sim.reset(model, seed + 1000 * m_i + ep)
            ep += 1
            while True:
                if snap.tick % 3 == 0 and got < per_model:
                    out.append((model, snap))
                    got += 1
                res = sim.step(planner.plan(snap).jerk_command)
                snap = res.snapshot
                if res.done:
                    break
    sim.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--instances", type=at_least(1), default=1000)
    ap.add_argument("--seed", type=at_least(0), default=0)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
    from st_planner.planner import STPlanner
    instances = record_instances(-(-a.instances // len(MODELS)), a.seed)
    planner = STPlanner()
    for _, snap in instances[:50]:
        planner.plan(snap)  # warm caches
    times, sources, per_model = [], {}, {m: [] for m in MODELS}
    for model, snap in instances:
        t = time.perf_counter()
        plan = planner.plan(snap)
        dt = (time.perf_counter() - t) * 1e3
        times.append(dt)
        per_model[model].append(dt)
        sources[plan.source] = sources.get(plan.source, 0) + 1
    t = np.array(times)
    res = {"instances": int(t.size), "median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)),
           "max_ms": float(t.max()), "sources": sources,
           "per_model_median_ms": {m: float(np.median(v)) for m, v in per_model.items()}}
    print(f"ST plan time over {t.size} instances from {', '.join(MODELS)} (one core): "
          f"median {res['median_ms']:.3f} ms, p99 {res['p99_ms']:.3f} ms, max {res['max_ms']:.2f} ms")
    print(f"  plan sources: {sources}")
    print("  median by model: " + ", ".join(f"{m} {v:.3f} ms" for m, v in res["per_model_median_ms"].items()))
    if a.json:
        a.json.write_text(json.dumps(res, indent=2))
    return 0
