"""Summaries of many episodes, with 95% confidence intervals (merge_world.statistics): the evaluator, the graph runner
and the tables."""
from __future__ import annotations

import math

import numpy as np

from merge_world.statistics import mean_interval, wilson_interval

# shares of the episodes in which the merge made a car behind the ego brake hard, at the drivers' limit, to a stop
IMPOSED_RATES = {"hard_braking_rate": lambda e: e["hard_braking_cars"] > 0,
                 "braking_at_limit_rate": lambda e: bool(e["imposed_at_limit"]),
                 "standstill_rate": lambda e: bool(e["follower_standstill"])}


def summarize(episodes: list[dict]) -> dict:
    """Rates and means over episode metric dicts (EpisodeMetrics.as_dict()). Time to merge: merged episodes only."""
    n = len(episodes)
    out: dict = {"episodes": n}
    if n == 0:
        return {"episodes": 0, **{k: math.nan for k in ("crash_rate", "merge_rate", "timeout_rate", "mean_abs_jerk",
                                                        "time_to_merge", "min_gap", "max_highway_brake", "return",
                                                        *IMPOSED_RATES, "imposed_max_brake")},
                **{k + "_ci95": [math.nan, math.nan] for k in ("crash_rate", "merge_rate", "timeout_rate",
                                                               "mean_abs_jerk", "time_to_merge", "min_gap",
                                                               "max_highway_brake", *IMPOSED_RATES,
                                                               "imposed_max_brake")},
                "fallback_commands": 0, "rejected_commands": 0}
    for name in ("crashed", "merged", "timed_out"):
        k = sum(1 for e in episodes if e["outcome"] == name)
        key = {"crashed": "crash_rate", "merged": "merge_rate", "timed_out": "timeout_rate"}[name]
        out[key] = k / n if n else math.nan
        out[key + "_ci95"] = list(wilson_interval(k, n))
    for key, vals in (("mean_abs_jerk", [e["mean_abs_jerk"] for e in episodes]),
                      ("time_to_merge", [e["time_to_merge"] for e in episodes if e["outcome"] == "merged"]),
                      ("min_gap", [e["min_gap"] for e in episodes]),
                      ("max_highway_brake", [e["max_highway_brake"] for e in episodes])):
        m, lo, hi = mean_interval(vals)
        out[key] = m
        out[key + "_ci95"] = [lo, hi]
    if all("imposed_max_brake" in e for e in episodes):   # what the merge imposed on the cars behind the ego
        for key, hit in IMPOSED_RATES.items():
            k = sum(1 for e in episodes if hit(e))
            out[key], out[key + "_ci95"] = k / n, list(wilson_interval(k, n))
        m, lo, hi = mean_interval([e["imposed_max_brake"] for e in episodes])
        out["imposed_max_brake"], out["imposed_max_brake_ci95"] = m, [lo, hi]
    if episodes and all("return" in e for e in episodes):
        out["return"] = float(np.mean([e["return"] for e in episodes]))
    out["fallback_commands"] = int(sum(e.get("fallback_commands", 0) for e in episodes))
    out["rejected_commands"] = int(sum(e.get("rejected_commands", 0) for e in episodes))
    if episodes and all("rules" in e for e in episodes):
        rules: dict[str, int] = {}
        for e in episodes:
            for k, c in e["rules"].items():
                rules[k] = rules.get(k, 0) + int(c)
        out["rules"] = dict(sorted(rules.items(), key=lambda kv: -kv[1]))
    return out


def format_summary(s: dict, title: str = "") -> str:
    def pct(key):
        lo, hi = s[key + "_ci95"]
        return f"{100 * s[key]:6.2f}%  [{100 * lo:.2f}, {100 * hi:.2f}]"

    def num(key, unit):
        lo, hi = s[key + "_ci95"]
        return f"{s[key]:7.3f} {unit}  [{lo:.3f}, {hi:.3f}]"
    rows = [f"{title} ({s['episodes']} episodes)" if title else f"{s['episodes']} episodes",
            f"  crash rate      {pct('crash_rate')}",
            f"  merge rate      {pct('merge_rate')}",
            f"  timeout rate    {pct('timeout_rate')}",
            f"  mean |jerk|     {num('mean_abs_jerk', 'm/s^3')}",
            f"  time to merge   {num('time_to_merge', 's')}",
            f"  closest gap     {num('min_gap', 'm')}",
            f"  highway braking {num('max_highway_brake', 'm/s^2')}"]
    if "hard_braking_rate" in s:
        rows += [f"  imposed braking {num('imposed_max_brake', 'm/s^2')}  (the strongest of a car behind the ego)",
                 f"    a car behind brakes hard   {pct('hard_braking_rate')}  (beyond comfortable_decel)",
                 f"    ... at the drivers' limit  {pct('braking_at_limit_rate')}",
                 f"    ... to a standstill        {pct('standstill_rate')}"]
    rows.append(f"  fallback / rejected commands: {s['fallback_commands']} / {s['rejected_commands']}")
    if s.get("rules"):
        ticks = sum(s["rules"].values())
        rows.append("  ticks by rule   " + ", ".join(f"{k} {100 * n / ticks:.1f}%" for k, n in s["rules"].items()))
    return "\n".join(rows)
