"""Summaries of many episodes, with 95% confidence intervals (the evaluator, the graph runner and the tables)."""
from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054


def wilson_interval(k: int, n: int) -> tuple[float, float]:
    """95% Wilson score interval of a rate k/n (sane at 0 and 1, unlike the normal approximation)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + Z95 ** 2 / n
    c = (p + Z95 ** 2 / (2 * n)) / d
    h = Z95 * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def mean_interval(values) -> tuple[float, float, float]:
    """(mean, lo, hi) with a normal-approximation 95% interval; NaNs when empty."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    m = float(x.mean())
    if x.size == 1:
        return (m, m, m)
    h = Z95 * float(x.std(ddof=1)) / math.sqrt(x.size)
    return (m, m - h, m + h)


def summarize(episodes: list[dict]) -> dict:
    """Rates and means over episode metric dicts (EpisodeMetrics.as_dict()). Time to merge: merged episodes only."""
    n = len(episodes)
    out: dict = {"episodes": n}
    if n == 0:
        return {"episodes": 0, **{k: math.nan for k in ("crash_rate", "merge_rate", "timeout_rate", "mean_abs_jerk",
                                                        "time_to_merge", "min_gap", "max_highway_brake", "return")},
                **{k + "_ci95": [math.nan, math.nan] for k in ("crash_rate", "merge_rate", "timeout_rate",
                                                               "mean_abs_jerk", "time_to_merge", "min_gap",
                                                               "max_highway_brake")},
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
            f"  highway braking {num('max_highway_brake', 'm/s^2')}",
            f"  fallback / rejected commands: {s['fallback_commands']} / {s['rejected_commands']}"]
    if s.get("rules"):
        ticks = sum(s["rules"].values())
        rows.append("  ticks by rule   " + ", ".join(f"{k} {100 * n / ticks:.1f}%" for k, n in s["rules"].items()))
    return "\n".join(rows)
