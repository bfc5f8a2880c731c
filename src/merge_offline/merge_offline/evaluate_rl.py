"""Deterministic evaluation of a jerk policy on the merge task, straight on :class:`MergeSimulation` (no ROS, no gym).

    rows = run_episodes(load_policy("models/heavy"), "heavy", eval_seeds(200))
    print(summarize(rows))

Command line: ``python -m merge_offline.evaluate_rl models/heavy --traffic heavy --episodes 200 [--csv out.csv]``.

The metrics follow the paper: crash rate and merge rate over episodes, mean absolute jerk averaged over episodes
(each episode's mean over its ticks), time to merge averaged over the merged episodes only.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from typing import Any, Callable, Iterable, Sequence

from sumo_bridge.episodes import PolicyAgent, run_episode
from sumo_bridge.metrics import summarize  # noqa: F401  (re-exported: the summary every tool prints)
from sumo_bridge.reward import RewardWeights
from sumo_bridge.simulation import MergeSimulation
from merge_world.progress import progress
from merge_world.seeds import VALIDATION
from merge_world.world import WorldSnapshot

EVAL_SEED_BASE = VALIDATION.start  # held-out scenario seeds (merge_world.seeds)


def eval_seeds(n: int, base: int = EVAL_SEED_BASE) -> list[int]:
    return [base + k for k in range(n)]


def _as_callable(policy: Any) -> Callable[[WorldSnapshot], float]:
    if hasattr(policy, "act_snapshot"):
        return policy.act_snapshot
    if callable(policy):
        return policy
    raise TypeError("policy must have act_snapshot(snapshot) or be callable(snapshot) -> jerk")


def run_episodes(policy: Any, traffic: str, seeds: Iterable[int], sim: MergeSimulation | None = None,
                 weights: RewardWeights = RewardWeights(), bar=None) -> list[dict]:
    """One episode per seed (sumo_bridge.episodes.run_episode): sim.metrics.as_dict() per episode plus ``return``
    (the paper's RL reward summed over the episode, undiscounted).

    ``sim``: reuse this simulation (libsumo allows one per process: pass the training env's to evaluate in-process).
    ``bar``: a progress bar (merge_world.progress) to advance by each finished episode.
    """
    agent = PolicyAgent(_as_callable(policy), "rl")
    own = sim is None
    sim = sim or MergeSimulation()
    try:
        rows = []
        for seed in seeds:
            rows.append(run_episode(sim, agent, traffic, int(seed), reward_weights=weights))
            if bar is not None:
                bar.update(1)
        return rows
    finally:
        if own:
            sim.close()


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
    from ddpg_policy.artefact import load_policy
    policy = load_policy(args.artefact)
    traffic = args.traffic or policy.metadata.get("traffic_model")
    t0 = time.perf_counter()
    with progress(total=args.episodes, desc=f"{args.artefact} on {traffic}", leave=False) as bar:
        rows = run_episodes(policy, traffic, eval_seeds(args.episodes, args.seed_base), bar=bar)
    summary = {"artefact": args.artefact, "traffic": traffic, **summarize(rows),
               "wall_s": round(time.perf_counter() - t0, 2)}
    if args.csv:
        write_rows_csv(rows, args.csv)
    json.dump(summary, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
