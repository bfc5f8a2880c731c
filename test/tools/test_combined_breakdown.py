"""merge_offline.combined_breakdown (scripts/combined_breakdown.py) accounts for every tick and every bit of jerk the
evaluator measures."""
from __future__ import annotations

from pathlib import Path

import pytest

from merge_offline.combined_breakdown import breakdown
from merge_offline.evaluation import evaluate

ROOT = Path(__file__).resolve().parents[2]


def test_breakdown_matches_the_evaluator():
    r = breakdown(ROOT / "models" / "heavy", "heavy", 2, 7, True)
    ev = evaluate("combined", "heavy", 2, 7, 1, {"trained_on": "heavy"})
    assert r["ticks"] == sum(e["ticks"] for e in ev)
    assert r["mean_abs_jerk"] == pytest.approx(sum(e["mean_abs_jerk"] * e["ticks"] for e in ev) / r["ticks"])
    rules = {}
    for e in ev:
        for k, n in e["rules"].items():
            rules[k] = rules.get(k, 0) + n
    assert {k: round(v["ticks_share"] * r["ticks"]) for k, v in r["by_rule"].items()} == rules
    for part in ("by_rule", "by_controller"):
        assert sum(v["ticks_share"] for v in r[part].values()) == pytest.approx(1.0)
        assert sum(v["share_of_all_jerk"] for v in r[part].values()) == pytest.approx(1.0)
