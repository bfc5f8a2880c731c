"""Reproduce the paper's Tables I, II and III: each cell (crash rate, mean absolute jerk, time to merge for RL, the
ST solver and the combination) beside the paper's value, N episodes per cell, the three agents on the same seeds.

    scripts/reproduce_paper.py --episodes 4000 --workers 2 --out docs/paper_tables.md

Table III evaluates RL trained on medium on heavy and low traffic, and RL trained on moderate on slow and fast.
The RL weights are the shipped models/<traffic>/ artefacts. Results are cached per evaluation in --cache so an
interrupted run resumes.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from merge_world.cli import at_least
from merge_world.progress import progress, write_above
from merge_world.seeds import TEST, guard_test_range

# the paper's values: (crash rate %, mean abs jerk, time to merge) per agent
PAPER = {
    ("heavy", "heavy"): {"rl": (0.225, 0.352, 25.00), "st": (0.0, 1.105, 29.84), "combined": (0.0, 0.780, 28.79)},
    ("medium", "medium"): {"rl": (0.8, 0.428, 22.13), "st": (0.0, 1.262, 28.64), "combined": (0.0, 0.686, 26.56)},
    ("low", "low"): {"rl": (0.325, 0.288, 22.05), "st": (0.0, 1.074, 25.66), "combined": (0.0, 0.535, 23.70)},
    ("slow", "heavy"): {"rl": (0.225, 0.352, 25.00), "st": (0.0, 1.105, 29.84), "combined": (0.0, 0.780, 28.79)},
    ("moderate", "moderate"): {"rl": (0.55, 0.325, 17.43), "st": (0.0, 1.280, 20.34),
                               "combined": (0.0, 0.561, 18.09)},
    ("fast", "fast"): {"rl": (0.225, 0.431, 13.72), "st": (0.0, 1.153, 14.48), "combined": (0.0, 0.737, 14.43)},
    ("heavy", "medium"): {"rl": (21.20, 0.479, 23.29), "st": (0.0, 1.105, 29.84), "combined": (0.175, 1.128, 24.70)},
    ("low", "medium"): {"rl": (1.025, 0.545, 21.43), "st": (0.0, 1.074, 25.66), "combined": (0.05, 1.047, 22.80)},
    ("slow", "moderate"): {"rl": (85.1, 0.838, 23.81), "st": (0.0, 1.105, 29.84), "combined": (0.0, 1.196, 24.40)},
    ("fast", "moderate"): {"rl": (18.8, 0.558, 15.29), "st": (0.0, 1.153, 14.48), "combined": (0.0, 0.651, 15.48)},
}
TABLES = [
    ("Table I: traffic density", [("heavy", "heavy"), ("medium", "medium"), ("low", "low")]),
    ("Table II: traffic speed", [("slow", "heavy"), ("moderate", "moderate"), ("fast", "fast")]),
    ("Table III: out of distribution (evaluated on / RL trained on)",
     [("heavy", "medium"), ("low", "medium"), ("slow", "moderate"), ("fast", "moderate")]),
]
AGENTS = ("rl", "st", "combined")
SAME_AS = {"slow": "heavy"}   # config/traffic_models.yaml: "slow" is an alias of "heavy": evaluated once


def model_hash(trained_on: str) -> str:
    """First 12 hex digits of the sha256 of the shipped actor for a traffic model."""
    import hashlib

    from merge_offline.agents import default_model_dir
    return hashlib.sha256((default_model_dir(trained_on) / "actor.pt").read_bytes()).hexdigest()[:12]


def planner_hash(agent: str) -> str:
    """First 12 hex digits of the sha256 of the ST planner's and the supervisor's configuration an agent plans with
    ('' for RL alone): a changed planner default is evaluated afresh, not served from an old cell."""
    import dataclasses
    import hashlib

    from merge_offline.agents import default_st_config, default_supervisor_config
    if agent == "rl":
        return ""
    cfg = {"st": dataclasses.asdict(dataclasses.replace(default_st_config(), warmup=False))}
    if agent == "combined":
        cfg["supervisor"] = dataclasses.asdict(default_supervisor_config())
    return hashlib.sha256(json.dumps(cfg, sort_keys=True).encode()).hexdigest()[:12]


# the packages whose code decides an episode's result: the world, the simulation, the planner, the policy, Algorithm 1
# and the offline agents that put them together
AGENT_CODE = ("merge_world", "sumo_bridge", "st_planner", "ddpg_policy", "merge_supervisor", "merge_offline")
EPISODE_FIELDS = ("seed", "outcome", "mean_abs_jerk", "time_to_merge", "max_highway_brake")   # kept per episode


def code_hash(packages: tuple[str, ...] = AGENT_CODE) -> str:
    """First 12 hex digits of a sha256 over the Python sources and installed configuration files of ``packages``
    (relative names and contents): a cell computed by other code is evaluated afresh, whatever the git revision."""
    import hashlib
    import importlib

    from merge_world.config import share_dir
    h = hashlib.sha256()
    for pkg in packages:
        folders = [Path(importlib.import_module(pkg).__file__).resolve().parent]
        try:
            folders.append(share_dir(pkg) / "config")
        except Exception:  # noqa: BLE001 - a package without installed configuration
            pass
        for folder in folders:
            for f in sorted(folder.rglob("*")):
                if f.is_file() and f.suffix in (".py", ".yaml") and "__pycache__" not in f.parts:
                    h.update(f"{pkg}/{f.relative_to(folder)}\0".encode())
                    h.update(f.read_bytes())
    return h.hexdigest()[:12]


IMPOSED_ROWS = (("hard_braking_rate", "a car behind the ego brakes hard (> comfortable_decel)"),
                ("braking_at_limit_rate", "... at the drivers' limit"), ("standstill_rate", "... to a standstill"))


def episode_rows(cell: dict) -> list[dict]:
    return [dict(zip(EPISODE_FIELDS, e)) for e in cell["per_episode"]]


def paired_rows(rows: dict[str, list[dict]], fmt) -> list[str]:
    """The table rows of one cell's paired comparisons against ST (merge_world.statistics)."""
    from merge_world.statistics import paired_summary, time_to_merge_where_all_merged

    def diff(agent: str, metric: str, digits: int) -> str:
        if agent == "st":
            return "-"
        d = paired_summary(rows[agent], rows["st"])[metric]
        return f"{d['mean']:+.{digits}f} [{d['ci95'][0]:+.{digits}f}, {d['ci95'][1]:+.{digits}f}] {d['verdict']}" \
            if d["n"] else "-"
    common = time_to_merge_where_all_merged(rows)
    merge_rate = {ag: sum(r["outcome"] == "merged" for r in rs) / len(rs) for ag, rs in rows.items()}
    return ["| | mean abs jerk - ST's, paired | " + " | ".join(diff(ag, "mean_abs_jerk", 3) for ag in AGENTS) + " |",
            "| | time to merge - ST's, both merged (s) | " + " | ".join(diff(ag, "time_to_merge", 2) for ag in AGENTS)
            + " |",
            f"| | time to merge where all three merged ({common['episodes']} episodes) | " + " | ".join(
                f"{fmt(common[ag]['mean'], 2)}" for ag in AGENTS) + " |",
            "| | merge rate | " + " | ".join(f"{100 * merge_rate[ag]:.2f}%" for ag in AGENTS) + " |"]


def main(argv=None) -> int:
    from merge_offline.evaluation import evaluate
    from merge_world.provenance import code_revision, provenance
    from sumo_bridge.metrics import summarize
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=at_least(1), default=4000, help="episodes per cell (the paper: 4000)")
    ap.add_argument("--seed", type=at_least(0), default=TEST.start,
                    help="first scenario seed (default: the test range, merge_world.seeds: looked at once, for the "
                         "report)")
    ap.add_argument("--workers", type=at_least(1), default=2)
    ap.add_argument("--out", type=Path, default=Path("docs/paper_tables.md"))
    ap.add_argument("--json", type=Path, default=None,
                    help="the tables' figures with their provenance (default: --out with .json)")
    ap.add_argument("--cache", type=Path, default=Path("runs/paper"))
    ap.add_argument("--agents", nargs="+", choices=AGENTS, default=list(AGENTS),
                    help="evaluate only these (e.g. st while the RL weights train); the report needs all three")
    ap.add_argument("--trained-on", nargs="+", default=None, metavar="TRAFFIC",
                    help="evaluate only the cells whose RL was trained on these models (the others stay cached)")
    a = ap.parse_args(argv)
    guard_test_range("reproduce_paper", a.seed, a.episodes, decides=False)
    a.cache.mkdir(parents=True, exist_ok=True)
    summaries: dict = {}
    t_start = time.perf_counter()
    to_evaluate = {}   # key -> (trained_on, cache file, weights, planner) of the cells not cached, in table order
    code = code_hash()
    for _, cells in TABLES:
        for traffic, trained_on in cells:
            for agent in AGENTS:
                # the ST solver has no training distribution: one evaluation per traffic model serves every table
                key = (SAME_AS.get(traffic, traffic), "-" if agent == "st" else trained_on, agent)
                if key in summaries or key in to_evaluate or agent not in a.agents or \
                        (a.trained_on and agent != "st" and trained_on not in a.trained_on):
                    continue
                # cached per weights, planner configuration and code: a re-trained model, a changed planner default
                # or changed code is evaluated afresh
                weights = "" if agent == "st" else "-w" + model_hash(trained_on)
                planner = (h := planner_hash(agent)) and "-p" + h
                f = a.cache / f"{agent}-{key[0]}-on-{key[1]}{weights}{planner}-c{code}-n{a.episodes}-s{a.seed}.json"
                if f.is_file():
                    summaries[key] = json.loads(f.read_text())
                else:
                    to_evaluate[key] = (trained_on, f, weights, planner)
    # one bar over every episode this run evaluates (cached cells cost nothing), the current cell in its description
    with progress(total=len(to_evaluate) * a.episodes, desc="paper tables") as bar:
        for key, (trained_on, f, weights, planner) in to_evaluate.items():
            agent = key[2]
            bar.set_description(f"{agent} on {key[0]}" + ("" if agent == "st" else f" (RL of {key[1]})"))
            t0 = time.perf_counter()
            res = evaluate(agent, key[0], a.episodes, a.seed, a.workers, {"trained_on": trained_on}, bar=bar)
            s = summarize(res)
            s.update(wall_s=time.perf_counter() - t0, workers=a.workers, agent=agent, traffic=key[0],
                     trained_on=key[1], weights_sha256=weights[2:] or None, planner_sha256=planner[2:] or None,
                     code_sha256=code, code_revision=code_revision(),
                     per_episode=[[r[k] for k in EPISODE_FIELDS] for r in res])
            f.write_text(json.dumps(s, indent=1))
            summaries[key] = s
            write_above(f"{agent:8s} {key[0]:8s} (RL trained on {key[1]}): crash {100 * s['crash_rate']:.3f}%  "
                        f"jerk {s['mean_abs_jerk']:.3f}  ttm {s['time_to_merge']:.2f}  ({s['wall_s']:.0f} s)")
    if set(a.agents) != set(AGENTS) or a.trained_on:
        print("partial run (--agents): no report written")
        return 0
    made = provenance(["reproduce_paper.py", *(sys.argv[1:] if argv is None else argv)])
    lines = ["# The paper's tables, reproduced", "",
             f"{a.episodes} episodes per cell, scenario seeds {a.seed}..{a.seed + a.episodes - 1} (the same episodes "
             f"for the three agents), written {made['date']} at code revision `{made['code_revision']}`, "
             f"generated by `scripts/reproduce_paper.py --episodes {a.episodes} --seed {a.seed}`, "
             f"{(time.perf_counter() - t_start) / 60:.0f} min of this run's wall time; the cells' own evaluations "
             f"(each cell's wall_s, whichever run computed it) {sum(v.get('wall_s', 0) for v in summaries.values()) / 60:.0f}"
             f" min in all (worker counts: {', '.join(sorted({str(v.get('workers', 'not recorded')) for v in summaries.values()}))})."
             f" The cells were computed by code {code} (sha256 of the agents' packages, in every cell's cache key) at "
             f"revision(s) {', '.join(sorted({str(v.get('code_revision')) for v in summaries.values()}))}."
             " Each cell: ours (paper). "
             "Crash-rate intervals are 95% Wilson intervals. Below each cell's paper rows, the paired comparisons "
             "against ST on the same seeds: the mean per-episode difference with its 95% interval (better / worse "
             "only where the interval excludes 0; time to merge only over the episodes both merged), the time to "
             "merge of each agent over the episodes that all three merged, and the merge rate; then the braking the "
             "merge imposed on the highway cars behind the ego (merge_world/imposed_braking.py, thresholds in "
             "sumo_bridge's config/scenario.yaml): the share of episodes in which one of them braked harder than "
             "comfortable, at the drivers' limit, or to a standstill (95% Wilson intervals).", ""]

    def fmt(v, digits):
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"
    for title, cells in TABLES:
        lines += [f"## {title}", "", "| traffic | metric | RL | ST | Combined |", "|---|---|---|---|---|"]
        for traffic, trained_on in cells:
            label = traffic if traffic == trained_on else f"{traffic} (= {trained_on})" \
                if SAME_AS.get(traffic) == trained_on else f"{traffic} (RL trained on {trained_on})"
            ss = {ag: summaries[(SAME_AS.get(traffic, traffic), "-" if ag == "st" else trained_on, ag)] for ag in AGENTS}
            paper = PAPER[(traffic, trained_on)]
            crash = []
            for ag in AGENTS:
                lo, hi = ss[ag]["crash_rate_ci95"]
                crash.append(f"{100 * ss[ag]['crash_rate']:.3f}% [{100 * lo:.2f}, {100 * hi:.2f}] ({paper[ag][0]}%)")
            lines.append(f"| {label} | crash rate | " + " | ".join(crash) + " |")
            lines.append("| | mean abs jerk | " + " | ".join(
                f"{fmt(ss[ag]['mean_abs_jerk'], 3)} ({paper[ag][1]})" for ag in AGENTS) + " |")
            lines.append("| | time to merge (s) | " + " | ".join(
                f"{fmt(ss[ag]['time_to_merge'], 2)} ({paper[ag][2]})" for ag in AGENTS) + " |")
            lines += paired_rows({ag: episode_rows(ss[ag]) for ag in AGENTS}, fmt)
            for key, name in IMPOSED_ROWS:   # not in the paper: what the merge imposes on the cars behind the ego
                lines.append(f"| | {name} | " + " | ".join(
                    f"{100 * ss[ag][key]:.2f}% [{100 * ss[ag][key + '_ci95'][0]:.2f}, "
                    f"{100 * ss[ag][key + '_ci95'][1]:.2f}]" for ag in AGENTS) + " |")
        lines.append("")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines))
    out_json = a.json or a.out.with_suffix(".json")
    cells = [{k: v for k, v in summaries[key].items() if k != "per_episode"} for key in summaries]
    out_json.write_text(json.dumps({**made, "episodes": a.episodes, "seeds": [a.seed, a.seed + a.episodes - 1],
                                    "code_sha256": code, "wall_min": (time.perf_counter() - t_start) / 60,
                                    "cells": cells}, indent=1))
    print(f"wrote {a.out} and {out_json}")
    return 0
