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


# ------------------------------------------------------------------ paired comparisons (the same seeds)
PAIRED_METRICS = ("mean_abs_jerk", "time_to_merge")


def _finite(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def paired_diffs(rows: list[dict], baseline: list[dict], key=lambda r: r["seed"]) -> tuple[int, dict[str, list]]:
    """Per-episode differences ``rows`` minus ``baseline`` over the episodes (``key``: the seed) both ran, in key
    order: mean |jerk| on every common episode; time to merge only where both merged, so that a crash or a timeout
    cannot make an agent look faster. Returns (episodes in common, metric -> differences)."""
    mine: dict = {}
    base: dict = {}
    for r in rows:
        mine.setdefault(key(r), r)      # a repeated episode (pooled files): its first row
    for r in baseline:
        base.setdefault(key(r), r)
    common = sorted(set(mine) & set(base), key=repr)
    diffs: dict[str, list] = {m: [] for m in PAIRED_METRICS}
    for k in common:
        a, b = mine[k], base[k]
        if _finite(a.get("mean_abs_jerk")) and _finite(b.get("mean_abs_jerk")):
            diffs["mean_abs_jerk"].append(a["mean_abs_jerk"] - b["mean_abs_jerk"])
        if a["outcome"] == b["outcome"] == "merged" and _finite(a.get("time_to_merge")) \
                and _finite(b.get("time_to_merge")):
            diffs["time_to_merge"].append(a["time_to_merge"] - b["time_to_merge"])
    return len(common), diffs


def paired_summary(rows: list[dict], baseline: list[dict]) -> dict:
    """Mean difference and its 95% interval (paired, normal approximation) per metric: ``better`` / ``worse`` only
    where the interval excludes 0 (lower is better for both metrics), else ``no difference shown``."""
    common, diffs = paired_diffs(rows, baseline)
    out: dict = {"episodes_in_common": common}
    for m, d in diffs.items():
        mean, lo, hi = mean_interval(d)
        verdict = "better" if hi < 0 else "worse" if lo > 0 else "no difference shown"
        out[m] = {"mean": mean, "ci95": [lo, hi], "n": len(d), "verdict": verdict}
    return out


def time_to_merge_where_all_merged(groups: dict[str, list[dict]]) -> dict:
    """Each agent's mean time to merge (95% interval) over the seeds that every agent of ``groups`` merged: a
    comparison that an agent's crashes or timeouts cannot flatter."""
    merged = [{r["seed"] for r in rows if r["outcome"] == "merged"} for rows in groups.values()]
    seeds = set.intersection(*merged) if merged else set()
    out: dict = {"episodes": len(seeds)}
    for name, rows in groups.items():
        m, lo, hi = mean_interval([r["time_to_merge"] for r in rows if r["seed"] in seeds])
        out[name] = {"mean": m, "ci95": [lo, hi]}
    return out
