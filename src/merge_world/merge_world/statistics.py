"""Confidence intervals of episode results, and the paired comparison of two agents on the same seeds: the one
implementation the evaluator, the tables, the selection and the reports use (ROS-free, numpy only)."""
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


PAIRED_METRICS = ("mean_abs_jerk", "time_to_merge")


def finite(x) -> bool:
    """A real, finite number (None, a bool, NaN or inf is not)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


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
        if finite(a.get("mean_abs_jerk")) and finite(b.get("mean_abs_jerk")):
            diffs["mean_abs_jerk"].append(a["mean_abs_jerk"] - b["mean_abs_jerk"])
        if a["outcome"] == b["outcome"] == "merged" and finite(a.get("time_to_merge")) \
                and finite(b.get("time_to_merge")):
            diffs["time_to_merge"].append(a["time_to_merge"] - b["time_to_merge"])
    return len(common), diffs


def paired_summary(rows: list[dict], baseline: list[dict]) -> dict:
    """Mean difference and its 95% interval (paired, normal approximation) per metric, with its ``verdict``."""
    common, diffs = paired_diffs(rows, baseline)
    out: dict = {"episodes_in_common": common}
    for m, d in diffs.items():
        mean, lo, hi = mean_interval(d)
        out[m] = {"mean": mean, "ci95": [lo, hi], "n": len(d), "verdict": verdict(lo, hi, len(d))}
    return out


def verdict(lo: float, hi: float, n: int) -> str:
    """A paired difference's verdict (lower is better): ``better`` / ``worse`` only where its 95% interval excludes
    0, and never from a single pair (whose interval is a point)."""
    if n < 2:
        return "no difference shown"
    return "better" if hi < 0 else "worse" if lo > 0 else "no difference shown"


def paired_rate_difference(rows: list[dict], baseline: list[dict], outcome: str = "crashed") -> dict:
    """The difference of two agents' rates of an ``outcome`` on the seeds both ran, per episode (1, 0 or -1), with
    a paired 95% interval and its ``verdict`` (lower is better)."""
    base = {r["seed"]: r for r in baseline}
    d = [(r["outcome"] == outcome) - (base[r["seed"]]["outcome"] == outcome) for r in rows if r["seed"] in base]
    mean, lo, hi = mean_interval(d)
    return {"mean": mean, "ci95": [lo, hi], "n": len(d), "verdict": verdict(lo, hi, len(d))}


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
