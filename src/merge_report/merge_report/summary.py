"""Summaries over per-episode rows, in the per-episode format of evaluate --json (a recording's episodes are put into
it, merge_report.recording.EpisodeTrace.metrics), so a recording and an evaluation share the summary and its
plots: outcome counts, time to merge, mean |jerk|, the ticks by rule, and the paired differences of agents that
ran on the same seeds."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from merge_world.statistics import finite

OUTCOME_ORDER = ("merged", "crashed", "timed_out")
PAIRED_METRICS = {"mean_abs_jerk": "mean |jerk| (m/s³)", "time_to_merge": "time to merge (s)"}


@dataclass
class GroupSummary:
    """The episodes of one agent (or one recording)."""
    label: str
    episodes: int
    outcomes: dict[str, int]                 # episodes by outcome, OUTCOME_ORDER first
    time_to_merge: list[float]               # s, merged episodes only
    mean_abs_jerk: list[float]               # m/s^3, every episode with a finite value
    rules: dict[str, int] = field(default_factory=dict)   # ticks by rule; empty when no episode carries rules

    def rate(self, outcome: str) -> float:
        return self.outcomes.get(outcome, 0) / self.episodes if self.episodes else math.nan


def summarize(label: str, rows: list[dict]) -> GroupSummary:
    outcomes = {o: 0 for o in OUTCOME_ORDER}
    rules: dict[str, int] = {}
    for r in rows:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
        for rule, n in (r.get("rules") or {}).items():
            rules[rule] = rules.get(rule, 0) + int(n)
    return GroupSummary(
        label=label, episodes=len(rows), outcomes=outcomes,
        time_to_merge=[float(r["time_to_merge"]) for r in rows
                       if r["outcome"] == "merged" and finite(r.get("time_to_merge"))],
        mean_abs_jerk=[float(r["mean_abs_jerk"]) for r in rows if finite(r.get("mean_abs_jerk"))],
        rules=dict(sorted(rules.items(), key=lambda kv: -kv[1])))


def mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else math.nan


@dataclass
class PairedDifferences:
    """One agent against the baseline on the seeds both ran: agent minus baseline, per seed."""
    agent: str
    baseline: str
    seeds: int                                # seeds in common
    diffs: dict[str, list[float]]             # metric -> per-seed differences (time to merge: both merged)


def paired_differences(groups: dict[str, list[dict]], baseline: str) -> list[PairedDifferences]:
    """Every other group against ``baseline`` over the (traffic model, seed) pairs both hold
    (merge_world.statistics.paired_diffs, the tables' rule); [] without a baseline group or without a seed in common."""
    from merge_world.statistics import paired_diffs
    if baseline not in groups:
        return []
    out = []
    for label, rows in groups.items():
        if label == baseline:
            continue
        common, diffs = paired_diffs(rows, groups[baseline], key=lambda r: (r.get("traffic_model", ""), r.get("seed")))
        if common:
            out.append(PairedDifferences(label, baseline, common, diffs))
    return out
