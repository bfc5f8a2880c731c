"""Plan-time benchmark on synthetic scenes: python -m st_planner.bench [n_scenes] [seed]

Scenes: ego 0..160 m before the merge at 5..25 m/s, a platoon at 7..15 m/s spaced 1.2..2.0 s.  Besides single
random snapshots it also runs closed-loop episodes (the plan's jerk command applied through f-hat) so that the
states the planner sees are the ones it produces.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from .planner import STPlanner
from .prediction import step_world
from .scenes import random_scene


def main(n: int = 1000, seed: int = 0) -> dict:
    t0 = time.perf_counter()
    planner = STPlanner()
    build_s = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    totals, sources = [], {}
    parts = {"predict": [], "dp": [], "exact": [], "qp": []}
    for _ in range(n):
        p = planner.plan(random_scene(rng))
        totals.append(p.timing["total"])
        for k in parts:
            parts[k].append(p.timing[k])
        sources[p.source] = sources.get(p.source, 0) + 1
    # closed loop
    loop_tot, loop_src, crashes = [], {}, 0
    for _ in range(max(1, n // 100)):
        snap = random_scene(rng, ego_a=0.0)
        for _ in range(150):
            p = planner.plan(snap)
            loop_tot.append(p.timing["total"])
            loop_src[p.source] = loop_src.get(p.source, 0) + 1
            snap = step_world(snap, p.jerk_command, snap.dt, planner.cfg)
            if snap.ego.s >= snap.goal_s:
                break
    totals = np.array(totals)
    lt = np.array(loop_tot)
    out = {
        "construct_s": build_s,
        "random_median_ms": float(np.median(totals)), "random_p99_ms": float(np.percentile(totals, 99)),
        "random_max_ms": float(totals.max()), "random_sources": sources,
        "parts_median_ms": {k: float(np.median(v)) for k, v in parts.items()},
        "parts_p99_ms": {k: float(np.percentile(v, 99)) for k, v in parts.items()},
        "loop_median_ms": float(np.median(lt)), "loop_p99_ms": float(np.percentile(lt, 99)),
        "loop_plans": int(lt.size), "loop_sources": loop_src,
    }
    out["planner_stats"] = dict(planner.stats)
    for k, v in out.items():
        print(f"{k}: {v}")
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
