"""Where the combined agent's jerk comes from: per Algorithm 1 rule and per controller, the share of ticks and the
mean |applied jerk|, and how often the controller switches, over N in-process episodes.

    source scripts/env.sh && python scripts/combined_breakdown.py --model models/heavy --traffic heavy --episodes 40 \\
        [--seed 10000000] [--no-strictly-better]
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from merge_world.cli import at_least
from merge_world.seeds import VALIDATION, guard_test_range


def breakdown(model: Path, traffic: str, episodes: int, seed: int, strictly_better: bool) -> dict:
    from merge_offline.agents import make_agent
    from merge_supervisor.algorithm1 import SupervisorConfig, decide
    from sumo_bridge.simulation import MergeSimulation
    agent = make_agent("combined", model_dir=model, supervisor_config=SupervisorConfig(strictly_better=strictly_better))
    sim = MergeSimulation()
    by_rule: dict[str, list[float]] = {}
    by_controller: dict[str, list[float]] = {}
    switches = merged = 0
    try:
        for s in range(seed, seed + episodes):
            snap, previous = sim.reset(traffic, s), None
            while True:
                d = decide(snap, agent.policy, agent.planner.plan, agent.cfg)
                res = sim.step(d.jerk)
                by_rule.setdefault(d.rule, []).append(abs(res.applied_jerk))
                by_controller.setdefault(d.controller, []).append(abs(res.applied_jerk))
                switches += previous is not None and previous != d.controller
                previous, snap = d.controller, res.snapshot
                if res.done:
                    merged += res.outcome.name == "MERGED"
                    break
    finally:
        sim.close()
    ticks = sum(len(v) for v in by_rule.values())

    def rows(groups):
        return {k: {"ticks_share": len(v) / ticks, "mean_abs_jerk": sum(v) / len(v),
                    "share_of_all_jerk": sum(v) / sum(sum(x) for x in groups.values())}
                for k, v in sorted(groups.items(), key=lambda kv: -len(kv[1]))}
    return {"model": str(model), "traffic": traffic, "episodes": episodes, "seed": seed,
            "strictly_better": strictly_better, "ticks": ticks, "merged": merged,
            "mean_abs_jerk": sum(sum(v) for v in by_rule.values()) / ticks if ticks else math.nan,
            "switches_per_episode": switches / episodes, "by_rule": rows(by_rule), "by_controller": rows(by_controller)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, required=True, help="RL artefact folder")
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--episodes", type=at_least(1), default=40)
    ap.add_argument("--seed", type=at_least(0), default=VALIDATION.start, help="first seed (default: the validation range)")
    ap.add_argument("--no-strictly-better", dest="strictly_better", action="store_false")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    guard_test_range("combined_breakdown", a.seed, a.episodes, decides=True)
    r = breakdown(a.model, a.traffic, a.episodes, a.seed, a.strictly_better)
    print(f"{r['episodes']} episodes ({r['merged']} merged), {r['ticks']} ticks, mean |jerk| {r['mean_abs_jerk']:.3f}, "
          f"{r['switches_per_episode']:.1f} controller switches per episode")
    for title in ("by_controller", "by_rule"):
        for k, v in r[title].items():
            print(f"  {k:20s} {100 * v['ticks_share']:5.1f}% of ticks  mean |jerk| {v['mean_abs_jerk']:.3f}  "
                  f"{100 * v['share_of_all_jerk']:5.1f}% of all |jerk|")
    if a.json:
        a.json.write_text(json.dumps(r, indent=1))
    return 0
