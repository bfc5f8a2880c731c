"""The paired comparison of the tables and the reports (merge_world.statistics): differences over the seeds both agents
ran, time to merge only where both merged, a verdict only where the 95% interval excludes 0."""
from __future__ import annotations

from merge_world.statistics import paired_summary, time_to_merge_where_all_merged


def ep(seed, outcome, jerk, ttm):
    return {"seed": seed, "outcome": outcome, "mean_abs_jerk": jerk, "time_to_merge": ttm}


def test_a_crash_cannot_make_an_agent_look_faster():
    st = [ep(s, "merged", 1.0, 20.0) for s in range(10)]
    fast_crasher = [ep(s, "crashed", 0.5, 5.0) if s < 5 else ep(s, "merged", 0.5, 21.0) for s in range(10)]
    d = paired_summary(fast_crasher, st)
    assert d["episodes_in_common"] == 10
    assert d["time_to_merge"]["n"] == 5 and d["time_to_merge"]["mean"] == 1.0
    assert d["time_to_merge"]["verdict"] == "worse"          # slower on every episode both merged
    assert d["mean_abs_jerk"]["n"] == 10 and d["mean_abs_jerk"]["verdict"] == "better"
    common = time_to_merge_where_all_merged({"st": st, "rl": fast_crasher})
    assert common["episodes"] == 5 and common["rl"]["mean"] == 21.0 and common["st"]["mean"] == 20.0


def test_no_verdict_where_the_interval_holds_zero_and_only_common_seeds_count():
    st = [ep(s, "merged", 1.0, 20.0) for s in range(6)]
    noisy = [ep(s, "merged", 1.0 + (0.3 if s % 2 else -0.3), 20.0) for s in range(3, 9)]
    d = paired_summary(noisy, st)
    assert d["episodes_in_common"] == 3
    assert d["mean_abs_jerk"]["verdict"] == "no difference shown"
    lo, hi = d["mean_abs_jerk"]["ci95"]
    assert lo < 0 < hi
