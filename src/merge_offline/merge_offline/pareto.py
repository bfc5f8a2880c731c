"""The paper's Figure 3: a grid search over ST planner configurations (weights, d_c, v*), each evaluated on the same
N episodes; time to merge against mean absolute jerk with the ST Pareto front marked and the DDPG agents overlaid.
Configurations that do not merge in 100% of the episodes are listed in the CSV and the report, not plotted.

    scripts/pareto_st.py --traffic heavy --episodes 20 --workers 2 --out docs/pareto

Writes <out>.csv (one row per configuration), <out>.png, <out>.md (the N, seeds and grid used) and <out>.json
(the command, date and code revision that produced them).
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np

from merge_world.cli import at_least
from merge_world.progress import progress
from merge_world.seeds import VALIDATION, guard_test_range

GRID = {  # the paper's configuration is w3 0.5, w4 10, w5 10, d_c 5, v* 30
    "v_star": [20.0, 25.0, 30.0],
    "w3": [0.1, 0.5, 2.0],
    "w4": [1.0, 10.0, 100.0],
    "w5": [1.0, 10.0, 100.0],
    "d_c": [3.0, 5.0, 8.0],
}


def _eval_config(job):
    overrides, traffic, seeds = job
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from merge_offline.agents import STAgent
    from st_planner.config import STPlannerConfig
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.metrics import summarize
    from sumo_bridge.simulation import MergeSimulation
    sim = _eval_config.sim = getattr(_eval_config, "sim", None) or MergeSimulation()
    agent = STAgent(STPlannerConfig(**overrides))
    s = summarize([run_episode(sim, agent, traffic, k) for k in seeds])
    return {**overrides, "merge_rate": s["merge_rate"], "crash_rate": s["crash_rate"],
            "mean_abs_jerk": s["mean_abs_jerk"], "time_to_merge": s["time_to_merge"]}


def _eval_numbered_config(numbered_job):
    """(k, _eval_config(job)): results taken as they finish are put back in grid order by k."""
    k, job = numbered_job
    return k, _eval_config(job)


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both coordinates (lower is better)."""
    keep = []
    for i, p in enumerate(points):
        if not any((q <= p).all() and (q < p).any() for j, q in enumerate(points) if j != i):
            keep.append(i)
    return np.array(keep, dtype=int)


def main(argv=None) -> int:
    from merge_world.provenance import provenance
    made = provenance()   # before any output is written: the revision of the code, not of a tree it made dirty
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--episodes", type=at_least(1), default=20)
    ap.add_argument("--seed", type=at_least(0), default=VALIDATION.start + 2_000_000,
                    help="first seed (default: in the validation range)")
    ap.add_argument("--workers", type=at_least(1), default=2)
    ap.add_argument("--limit", type=int, default=0, help="evaluate only the first K configurations (smoke test)")
    ap.add_argument("--rl-models", nargs="*", default=None, help="artefact folders to overlay (default: the shipped ones)")
    ap.add_argument("--out", type=Path, default=Path("docs/pareto"))
    a = ap.parse_args(argv)
    guard_test_range("pareto_st", a.seed, a.episodes, decides=True)   # it chooses planner parameters
    seeds = list(range(a.seed, a.seed + a.episodes))
    configs = [dict(zip(GRID, values)) for values in itertools.product(*GRID.values())]
    if a.limit:
        configs = configs[:a.limit]
    t0 = time.perf_counter()
    jobs = [(c, a.traffic, seeds) for c in configs]
    from merge_offline.evaluation import evaluate
    from merge_world.config import share_dir
    from sumo_bridge.metrics import summarize
    rl_dirs = [Path(p) for p in a.rl_models] if a.rl_models is not None else sorted(
        p for p in (share_dir("ddpg_policy") / "models").iterdir() if (p / "actor.pt").is_file())
    # one bar over every episode of the grid and of the DDPG overlay; a configuration's episodes count when it ends
    with progress(total=(len(jobs) + len(rl_dirs)) * a.episodes, desc=f"ST grid ({len(jobs)} configurations)") as bar:
        by_number = {}
        with mp.get_context("spawn").Pool(a.workers) as pool:
            for k, row in pool.imap_unordered(_eval_numbered_config, enumerate(jobs)):
                by_number[k] = row
                bar.update(a.episodes)
        rows = [by_number[k] for k in range(len(jobs))]
        # the DDPG agents on the same episodes
        rl_rows = []
        for d in rl_dirs:
            bar.set_description(f"DDPG {d.name}")
            s = summarize(evaluate("rl", a.traffic, a.episodes, a.seed, 1, {"model_dir": str(d)}, bar=bar))
            rl_rows.append({"model": d.name, "merge_rate": s["merge_rate"], "crash_rate": s["crash_rate"],
                            "mean_abs_jerk": s["mean_abs_jerk"], "time_to_merge": s["time_to_merge"]})
    wall = time.perf_counter() - t0
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with open(a.out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    ok = [r for r in rows if r["merge_rate"] == 1.0]
    failed = [r for r in rows if r["merge_rate"] < 1.0]
    pts = np.array([[r["mean_abs_jerk"], r["time_to_merge"]] for r in ok]) if ok else np.zeros((0, 2))
    front = pareto_front(pts) if len(pts) else np.array([], dtype=int)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    if len(pts):
        ax.scatter(pts[:, 0], pts[:, 1], s=12, color="tab:gray", alpha=0.6, label=f"ST configurations ({len(ok)})")
        fp = pts[front][np.argsort(pts[front][:, 0])]
        ax.plot(fp[:, 0], fp[:, 1], "-o", color="tab:blue", ms=4, label="ST Pareto front")
    paper_cfg = next((i for i, r in enumerate(ok) if (r["v_star"], r["w3"], r["w4"], r["w5"], r["d_c"]) ==
                      (30.0, 0.5, 10.0, 10.0, 5.0)), None)
    if paper_cfg is not None:
        ax.scatter(*pts[paper_cfg], marker="s", s=60, facecolor="none", edgecolor="k", label="paper's ST config")
    for r in rl_rows:
        ax.scatter(r["mean_abs_jerk"], r["time_to_merge"], marker="*", s=120,
                   label=f"DDPG {r['model']} (crash {100 * r['crash_rate']:.0f}%)")
    ax.set_xlabel("mean absolute jerk (m/s^3)")
    ax.set_ylabel("time to merge (s)")
    ax.set_title(f"{a.traffic} traffic, {a.episodes} episodes per point (seeds {seeds[0]}..{seeds[-1]})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out.with_suffix(".png"), dpi=120)
    # the CSV has no room for it: the command, date and code revision of every output are in <out>.json
    a.out.with_suffix(".json").write_text(json.dumps({**made, "grid": GRID, "episodes": a.episodes,
                                                      "seeds": [seeds[0], seeds[-1]], "wall_s": wall}, indent=2) + "\n")
    md = [f"# ST planner grid search ({a.traffic})", "",
          f"{len(configs)} configurations x {a.episodes} episodes (scenario seeds {seeds[0]}..{seeds[-1]}, the same "
          f"for every configuration and DDPG agent); grid {json.dumps(GRID)}; {wall / 60:.1f} min wall with "
          f"{a.workers} workers. Command: `{made['command']}`, {made['date']}, code revision "
          f"`{made['code_revision']}`.", "", f"Pareto front ({len(front)} configurations, lower-left is better):", "",
          "| v* | w3 | w4 | w5 | d_c | mean abs jerk | time to merge |", "|---|---|---|---|---|---|---|"]
    for i in front[np.argsort(pts[front][:, 0])] if len(front) else []:
        r = ok[i]
        md.append(f"| {r['v_star']} | {r['w3']} | {r['w4']} | {r['w5']} | {r['d_c']} | {r['mean_abs_jerk']:.3f} | "
                  f"{r['time_to_merge']:.2f} |")
    md += ["", "DDPG agents on the same episodes:", "", "| model | crash rate | mean abs jerk | time to merge |",
           "|---|---|---|---|"]
    md += [f"| {r['model']} | {100 * r['crash_rate']:.1f}% | {r['mean_abs_jerk']:.3f} | {r['time_to_merge']:.2f} |"
           for r in rl_rows]
    md += ["", f"Configurations without a 100% merge rate ({len(failed)}), not plotted:", ""]
    md += [f"- v* {r['v_star']}, w3 {r['w3']}, w4 {r['w4']}, w5 {r['w5']}, d_c {r['d_c']}: merge "
           f"{100 * r['merge_rate']:.0f}%, crash {100 * r['crash_rate']:.0f}%" for r in failed] or ["- none"]
    a.out.with_suffix(".md").write_text("\n".join(md) + "\n")
    print(f"{len(configs)} configurations in {wall:.0f} s; {len(ok)} merge 100%, Pareto front {len(front)}; "
          f"wrote {a.out}.csv/.png/.md/.json")
    return 0
