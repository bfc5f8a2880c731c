"""Deterministic evaluation of a jerk policy on the merge task, straight on :class:`MergeSimulation` (no ROS, no gym).

    rows = run_episodes(load_policy("models/heavy"), "heavy", eval_seeds(200))
    print(summarize(rows))

Command line: ``python -m ddpg_policy.evaluate_rl models/heavy --traffic heavy --episodes 200 [--csv out.csv]``.

The metrics follow the paper: crash rate and merge rate over episodes, mean absolute jerk averaged over episodes
(each episode's mean over its ticks), time to merge averaged over the merged episodes only.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from typing import Any, Callable, Iterable, Sequence

from sumo_bridge.reward import RewardWeights, reward
from sumo_bridge.simulation import MergeSimulation, Outcome
from sumo_bridge.world import WorldSnapshot

EVAL_SEED_BASE = 10_000_000  # held-out scenario seeds: training draws its seeds at random from [0, 2^62)


def eval_seeds(n: int, base: int = EVAL_SEED_BASE) -> list[int]:
    return [base + k for k in range(n)]


def _as_callable(policy: Any) -> Callable[[WorldSnapshot], float]:
    if hasattr(policy, "act_snapshot"):
        return policy.act_snapshot
    if callable(policy):
        return policy
    raise TypeError("policy must have act_snapshot(snapshot) or be callable(snapshot) -> jerk")


def run_episodes(policy: Any, traffic: str, seeds: Iterable[int], sim: MergeSimulation | None = None,
                 weights: RewardWeights = RewardWeights()) -> list[dict]:
    """One episode per seed: reset(traffic, seed), step(policy jerk) until done. Returns sim.metrics.as_dict() per
    episode plus ``return`` (the paper's RL reward summed over the episode, undiscounted).

    ``sim``: reuse this simulation (libsumo allows one per process: pass the training env's to evaluate in-process).
    """
    act = _as_callable(policy)
    own = sim is None
    sim = sim or MergeSimulation()
    rows = []
    try:
        for seed in seeds:
            snap = sim.reset(traffic, int(seed))
            ret = 0.0
            while True:
                jerk = float(act(snap))
                if not math.isfinite(jerk):
                    raise ValueError(f"policy returned a non-finite jerk {jerk!r} (seed {seed}, tick {snap.tick})")
                jerk = min(max(jerk, sim.limits.jerk_min), sim.limits.jerk_max)
                res = sim.step(jerk)
                ret += reward(res.outcome, jerk, weights)
                snap = res.snapshot
                if res.done:
                    break
            row = sim.metrics.as_dict()
            row["return"] = ret
            rows.append(row)
    finally:
        if own:
            sim.close()
    return rows


def summarize(rows: Sequence[dict]) -> dict:
    """merge/crash/timeout rates, mean |jerk| (over episodes), time to merge (over merged episodes), mean return."""
    n = len(rows)
    if n == 0:
        return {"episodes": 0, "merge_rate": math.nan, "crash_rate": math.nan, "timeout_rate": math.nan,
                "mean_abs_jerk": math.nan, "time_to_merge": math.nan, "return": math.nan}
    outcomes = [r["outcome"] for r in rows]
    merged = [r for r in rows if r["outcome"] == Outcome.MERGED.name.lower()]
    return {
        "episodes": n,
        "merge_rate": len(merged) / n,
        "crash_rate": outcomes.count(Outcome.CRASHED.name.lower()) / n,
        "timeout_rate": outcomes.count(Outcome.TIMED_OUT.name.lower()) / n,
        "mean_abs_jerk": sum(r["mean_abs_jerk"] for r in rows) / n,
        "time_to_merge": sum(r["time_to_merge"] for r in merged) / len(merged) if merged else math.nan,
        "return": sum(r["return"] for r in rows) / n,
    }


def write_rows_csv(rows: Sequence[dict], path) -> None:
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Evaluate a DDPG artefact folder on held-out scenario seeds.")
    ap.add_argument("artefact", help="folder with actor.pt and metadata.json")
    ap.add_argument("--traffic", default=None, help="traffic model (default: the one it was trained on)")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed-base", type=int, default=EVAL_SEED_BASE)
    ap.add_argument("--csv", default=None, help="write per-episode rows here")
    args = ap.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    from .artefact import load_policy
    policy = load_policy(args.artefact)
    traffic = args.traffic or policy.metadata.get("traffic_model")
    t0 = time.perf_counter()
    rows = run_episodes(policy, traffic, eval_seeds(args.episodes, args.seed_base))
    summary = {"artefact": args.artefact, "traffic": traffic, **summarize(rows),
               "wall_s": round(time.perf_counter() - t0, 2)}
    if args.csv:
        write_rows_csv(rows, args.csv)
    json.dump(summary, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
