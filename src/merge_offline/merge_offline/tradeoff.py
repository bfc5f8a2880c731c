"""An extension of the paper against the paper, per traffic model, paired on the same seeds: what it costs and what
it buys in time to merge, jerk and the braking a merge imposes on the highway cars behind the ego.

    merge_tradeoff --extension courtesy|liveness|switch|qp [--traffic T1,T2,..] [--traffic-file F]
                   [--episodes 200] [--seed 10000000] [--workers 2] [--json J] [--markdown M]

- courtesy: the paper's ST planner and Algorithm 1 beside their courtesy extension (the installed st_planner and
  merge_supervisor parameter files with ``courtesy`` on; docs/courtesy.md);
- liveness: ST, the paper's Algorithm 1 and Algorithm 1 with its liveness rule (the installed merge_supervisor
  file with ``liveness`` on; docs/liveness.md);
- switch: the RL agent and the paper's Algorithm 1 with one policy and with the traffic switch over the shipped
  policies (docs/traffic_switch.md; where none fits, the RL agent brakes and Algorithm 1 runs ST), and ST; by default on Table III's out-of-distribution cells, where the one
  policy is the cell's mismatched one (RL trained on medium on heavy and low, on moderate on slow and fast). The
  paired rows add the crash-rate difference.
- qp: the installed ST planner and the paper's Algorithm 1 beside the same with the QP smoother's polish off and/or
  its tolerances at 1e-5 (shipped: polish on, 1e-6): what a faster QP would change in the episodes, the measure a
  deliberate change of those settings is decided on (the shipped settings are not changed by this tool).

Per cell: merge, crash and timeout rates, mean time to merge and |jerk|, and the imposed-braking rates
(merge_world.imposed_braking: a car behind braking beyond 3 m/s^2, at its 6 m/s^2 limit, to a standstill). Per
traffic model: the extension's differences, per episode (time to merge where both merged), with a 95% interval. The
extensions' settings are chosen on this output, so it runs on validation seeds; the test range is refused. The
policy is the one shipped for the traffic model, or for --trained-on's (default heavy) where none is.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from merge_world.cli import at_least
from merge_world.seeds import VALIDATION, guard_test_range

TRAFFIC = ("heavy", "medium", "low", "moderate", "fast")
RATES = (("merge_rate", "merged"), ("crash_rate", "crashed"), ("timeout_rate", "timed out"),
         ("hard_braking_rate", "> 3 m/s^2"), ("braking_at_limit_rate", "at 6 m/s^2"),
         ("standstill_rate", "standstill"))


def courtesy_variants():
    """name -> (agent, options builder): each agent in the paper's configuration and with the courtesy extension."""
    from merge_offline.agents import (courteous_st_config, courteous_supervisor_config, paper_st_config,
                                      paper_supervisor_config)
    return {
        "st (paper)": ("st", lambda t: {"st_config": paper_st_config()}),
        "st (courteous)": ("st", lambda t: {"st_config": courteous_st_config()}),
        "combined (paper)": ("combined", lambda t: {"st_config": paper_st_config(), "trained_on": t,
                                                    "supervisor_config": paper_supervisor_config()}),
        "combined (courteous ST)": ("combined", lambda t: {"st_config": courteous_st_config(), "trained_on": t,
                                                           "supervisor_config": paper_supervisor_config()}),
        "combined (courteous ST + check)": ("combined", lambda t: {"st_config": courteous_st_config(),
                                                                   "trained_on": t,
                                                                   "supervisor_config": courteous_supervisor_config()}),
    }


COURTESY_PAIRS = (("st (courteous)", "st (paper)"), ("combined (courteous ST)", "combined (paper)"),
                  ("combined (courteous ST + check)", "combined (paper)"))


def liveness_variants():
    """name -> (agent, options builder): ST, the paper's Algorithm 1, and Algorithm 1 with the liveness rule."""
    import dataclasses
    from merge_offline.agents import paper_supervisor_config
    live = dataclasses.replace(paper_supervisor_config(), liveness=True)
    return {
        "st": ("st", lambda t: {}),
        "combined (paper)": ("combined", lambda t: {"trained_on": t, "supervisor_config": paper_supervisor_config()}),
        "combined (liveness)": ("combined", lambda t: {"trained_on": t, "supervisor_config": live}),
    }


LIVENESS_PAIRS = (("combined (paper)", "st"), ("combined (liveness)", "st"), ("combined (liveness)", "combined (paper)"))


def switch_variants():
    """name -> (agent, options builder): the RL agent and the paper's Algorithm 1 with one policy (the cell's
    mismatched one) and with the traffic switch over the shipped policies, and ST."""
    from merge_offline.agents import paper_supervisor_config
    return {
        "rl (one policy)": ("rl", lambda t: {"trained_on": t}),
        "rl (switch)": ("rl", lambda t: {"switch": True}),
        "st": ("st", lambda t: {}),
        "combined (one policy)": ("combined", lambda t: {"trained_on": t,
                                                         "supervisor_config": paper_supervisor_config()}),
        "combined (switch)": ("combined", lambda t: {"switch": True, "supervisor_config": paper_supervisor_config()}),
    }


def qp_variants():
    """name -> (agent, options builder): ST and the paper's Algorithm 1 with the installed QP settings and with
    cheaper ones (polish off, tolerances 1e-5, both)."""
    import dataclasses
    from merge_offline.agents import default_st_config, paper_supervisor_config
    shipped = default_st_config()
    tol = {"qp_eps_abs": 1e-5, "qp_eps_rel": 1e-5}
    configs = {"as shipped": shipped, "no polish": dataclasses.replace(shipped, qp_polish=False),
               "tol 1e-5": dataclasses.replace(shipped, **tol),
               "tol 1e-5, no polish": dataclasses.replace(shipped, **tol, qp_polish=False)}
    out = {f"st (QP {k})": ("st", lambda t, c=configs[k]: {"st_config": c})
           for k in ("as shipped", "tol 1e-5, no polish")}
    out.update({f"combined (QP {k})": ("combined", lambda t, c=c: {"st_config": c, "trained_on": t,
                                                                    "supervisor_config": paper_supervisor_config()})
                for k, c in configs.items()})
    return out


QP_PAIRS = (("st (QP tol 1e-5, no polish)", "st (QP as shipped)"),
            ("combined (QP no polish)", "combined (QP as shipped)"),
            ("combined (QP tol 1e-5)", "combined (QP as shipped)"),
            ("combined (QP tol 1e-5, no polish)", "combined (QP as shipped)"))
SWITCH_PAIRS = (("rl (switch)", "rl (one policy)"), ("combined (switch)", "combined (one policy)"),
                ("combined (switch)", "st"))
EXTENSIONS = {"courtesy": (courtesy_variants, COURTESY_PAIRS), "liveness": (liveness_variants, LIVENESS_PAIRS),
              "switch": (switch_variants, SWITCH_PAIRS), "qp": (qp_variants, QP_PAIRS)}
SHIPPED_POLICIES = TRAFFIC
# Table III's out-of-distribution cells: the traffic and the policy trained on other traffic that it evaluates there
MISMATCHED = {"heavy": "medium", "low": "medium", "slow": "moderate", "fast": "moderate"}
DEFAULT_TRAFFIC = {"courtesy": TRAFFIC, "liveness": TRAFFIC, "switch": tuple(MISMATCHED), "qp": TRAFFIC}


def policy_of(extension: str, traffic: str, trained_on: str) -> str:
    """The one policy a cell's one-policy agents run: for the switch, Table III's mismatched policy (--trained-on's
    elsewhere); for the others, the policy shipped for the traffic (--trained-on's where none is)."""
    if extension == "switch":
        return MISMATCHED.get(traffic, trained_on)
    return traffic if traffic in SHIPPED_POLICIES else trained_on


def run(extension: str, traffic: list[str], episodes: int, seed: int, workers: int, trained_on: str = "heavy",
        bar=None) -> dict:
    from merge_offline.evaluation import evaluate
    from merge_world.statistics import paired_rate_difference, paired_summary
    from sumo_bridge.metrics import summarize
    variants, pairs = EXTENSIONS[extension]
    out: dict = {}
    for t in traffic:
        policy = policy_of(extension, t, trained_on)
        rows = {name: evaluate(agent, t, episodes, seed, workers, options(policy), bar=bar)
                for name, (agent, options) in variants().items()}
        out[t] = {"policy": policy, "summary": {name: summarize(r) for name, r in rows.items()},
                  "paired": {f"{a} - {b}": {**paired_summary(rows[a], rows[b]),
                                            "crashed": paired_rate_difference(rows[a], rows[b], "crashed")}
                             for a, b in pairs},
                  "policies": {name: policy_ticks(r) for name, r in rows.items() if any("policies" in x for x in r)}}
    return out


def policy_ticks(rows: list[dict]) -> dict:
    """The share of ticks each policy drove (a switched agent's "policies" counts; "none": ST alone)."""
    total: dict = {}
    for r in rows:
        for name, n in r.get("policies", {}).items():
            total[name] = total.get(name, 0) + n
    ticks = sum(total.values())
    return {name: n / ticks for name, n in sorted(total.items())} if ticks else {}


def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.1f}"


def _num(x, digits=2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def markdown(result: dict) -> str:
    lines = []
    for t, cell in result["cells"].items():
        lines += [f"### {t}" + (f" (the {cell['policy']} policy)" if cell.get("policy", t) != t else ""), "",
                  "| agent | " + " | ".join(label + " (%)" for _, label in RATES)
                  + " | time to merge (s) | mean abs jerk |",
                  "|---|" + "---:|" * (len(RATES) + 2)]
        for name, s in cell["summary"].items():
            lines.append(f"| {name} | " + " | ".join(_pct(s.get(k)) for k, _ in RATES)
                         + f" | {_num(s['time_to_merge'])} | {_num(s['mean_abs_jerk'], 3)} |")
        lines += ["", "| paired (same seeds) | crash rate (points) [95% CI] | time to merge (s) [95% CI] | "
                      "mean abs jerk [95% CI] |", "|---|---|---|---|"]
        for pair, p in cell["paired"].items():
            ttm, jerk, crash = p["time_to_merge"], p["mean_abs_jerk"], p.get("crashed")
            crash_text = "-" if crash is None else (f"{_pct(crash['mean'])} [{_pct(crash['ci95'][0])}, "
                                                    f"{_pct(crash['ci95'][1])}] ({crash['verdict']})")
            lines.append(f"| {pair} | {crash_text} | {_num(ttm['mean'])} [{_num(ttm['ci95'][0])}, "
                         f"{_num(ttm['ci95'][1])}] ({ttm['verdict']}, n={ttm['n']}) | {_num(jerk['mean'], 3)} "
                         f"[{_num(jerk['ci95'][0], 3)}, {_num(jerk['ci95'][1], 3)}] ({jerk['verdict']}) |")
        for name, shares in cell.get("policies", {}).items():
            lines.append(f"\n{name} drove with: " + ", ".join(f"{k} {100 * v:.1f}% of ticks"
                                                            for k, v in shares.items()))
        lines.append("")
    return "\n".join(lines)


def main(argv=None, extension: str | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    if extension is None:
        ap.add_argument("--extension", required=True, choices=sorted(EXTENSIONS))
    ap.add_argument("--traffic", default=None, help="comma-separated traffic models (default: the paper's five; "
                    "for the switch, Table III's four out-of-distribution cells)")
    ap.add_argument("--traffic-file", type=Path, help="your traffic models, added to the shipped ones")
    ap.add_argument("--trained-on", default="heavy", help="the policy for a traffic model with none shipped")
    ap.add_argument("--episodes", type=at_least(1), default=200)
    ap.add_argument("--seed", type=int, default=VALIDATION.start)
    ap.add_argument("--workers", type=at_least(1), default=2)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--markdown", type=Path, default=None)
    a = ap.parse_args(argv)
    extension = extension or a.extension
    tool = f"{extension}_tradeoff"
    guard_test_range(tool, a.seed, a.episodes, decides=True)   # the extension's settings are chosen here
    import os
    from merge_world.config import ConfigError
    from sumo_bridge.scenario import export_traffic_file
    from merge_world.progress import progress
    from merge_world.provenance import provenance
    from sumo_bridge.scenario import load_traffic_models
    made = provenance()   # before any output is written: the revision of the code, not of a tree it made dirty
    traffic = [t.strip() for t in (a.traffic or ",".join(DEFAULT_TRAFFIC[extension])).split(",") if t.strip()]
    try:
        if a.traffic_file:
            export_traffic_file(a.traffic_file)   # the workers inherit it
        known = load_traffic_models()
    except ConfigError as exc:
        print(f"{tool}: {exc}", file=sys.stderr)
        return 2
    unknown = sorted(set(traffic) - set(known))
    if unknown:
        print(f"{tool}: unknown traffic model(s) {', '.join(unknown)}", file=sys.stderr)
        return 2
    if a.trained_on not in SHIPPED_POLICIES:
        print(f"{tool}: no shipped policy for --trained-on {a.trained_on!r} ({', '.join(SHIPPED_POLICIES)})",
              file=sys.stderr)
        return 2
    variants, _ = EXTENSIONS[extension]
    with progress(total=len(traffic) * len(variants()) * a.episodes, desc=f"{extension} trade-off") as bar:
        cells = run(extension, traffic, a.episodes, a.seed, a.workers, a.trained_on, bar)
    result = {"provenance": made, "extension": extension, "episodes": a.episodes, "seed": a.seed, "cells": cells}
    text = markdown(result)
    print(text)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(result, indent=2))
    if a.markdown:
        a.markdown.parent.mkdir(parents=True, exist_ok=True)
        a.markdown.write_text(f"<!-- written by {made['command']}, "
                              f"{made['date']}, {made['code_revision']} -->\n{text}")
    return 0


def courtesy_main(argv=None) -> int:
    """merge_courtesy_tradeoff: merge_tradeoff --extension courtesy (the command docs/courtesy_tradeoff.md names)."""
    return main(argv, extension="courtesy")
