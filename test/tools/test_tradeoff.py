"""The extensions' trade-off tool (merge_tradeoff: courtesy, liveness): its table from results, and the usage errors
it names (the test range, which a tool that chooses settings must not look at, an unknown traffic model, a policy
that is not shipped); the liveness variants are the paper's Algorithm 1 and the same with the rule on."""
import math
import subprocess
import sys
from pathlib import Path

from merge_offline.tradeoff import COURTESY_PAIRS as PAIRS, LIVENESS_PAIRS, RATES, liveness_variants, markdown

ROOT = Path(__file__).resolve().parents[2]


def run(*args, script="courtesy_tradeoff.py"):
    return subprocess.run([sys.executable, "scripts/" + script, *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_the_test_range_and_an_unknown_traffic_model_are_usage_errors():
    out = run("--seed", "40000000", "--episodes", "1")
    assert out.returncode == 2 and "overlap the test range" in out.stderr, out.stderr
    out = run("--traffic", "heavy,nosuch", "--episodes", "1")
    assert out.returncode == 2 and "unknown traffic model(s) nosuch" in out.stderr, out.stderr


def test_the_table_has_a_row_per_agent_and_a_paired_row_per_comparison():
    summary = {k: 0.25 for k, _ in RATES} | {"time_to_merge": 20.0, "mean_abs_jerk": 0.5}
    paired = {m: {"mean": -0.1, "ci95": [-0.2, -0.05], "n": 10, "verdict": "better"}
              for m in ("time_to_merge", "mean_abs_jerk")}
    names = sorted({n for pair in PAIRS for n in pair})
    cells = {"heavy": {"summary": {n: summary for n in names},
                       "paired": {f"{a} - {b}": paired for a, b in PAIRS}}}
    text = markdown({"cells": cells})
    assert text.count("| 25.0 |") >= len(names) and "### heavy" in text
    # the crash-rate column is "-" where a cell has no paired crash rates (the switch's cells have them)
    assert all(f"| {a} - {b} | - | -0.10 [-0.20, -0.05] (better, n=10)" in text for a, b in PAIRS), text
    crash = {"mean": -0.03, "ci95": [-0.045, -0.015], "n": 500, "verdict": "better"}
    cells["heavy"]["paired"] = {f"{a} - {b}": {**paired, "crashed": crash} for a, b in PAIRS}
    cells["heavy"]["policies"] = {"rl (switch)": {"heavy": 0.99, "none": 0.01}}
    text = markdown({"cells": cells})
    assert f"| {PAIRS[0][0]} - {PAIRS[0][1]} | -3.0 [-4.5, -1.5] (better) | -0.10" in text, text
    assert "rl (switch) drove with: heavy 99.0% of ticks, none 1.0% of ticks" in text
    nan = {**summary, "time_to_merge": math.nan}
    assert "| - |" in markdown({"cells": {"low": {"summary": {"st (paper)": nan}, "paired": {}}}})


def test_the_liveness_tradeoff_refuses_the_test_range_and_a_policy_that_is_not_shipped():
    out = run("--extension", "liveness", "--seed", "40000000", "--episodes", "1", script="tradeoff.py")
    assert out.returncode == 2 and "liveness_tradeoff: seeds 40000000..40000000 overlap the test range" in out.stderr
    out = run("--extension", "liveness", "--trained-on", "crawl", "--episodes", "1", script="tradeoff.py")
    assert out.returncode == 2 and "no shipped policy for --trained-on 'crawl'" in out.stderr, out.stderr
    out = run("--episodes", "1", script="tradeoff.py")
    assert out.returncode == 2 and "--extension" in out.stderr


def test_the_liveness_variants_differ_in_the_rule_alone():
    v = liveness_variants()
    assert set(v) == {n for pair in LIVENESS_PAIRS for n in pair}
    paper, live = (v[n][1]("heavy")["supervisor_config"] for n in ("combined (paper)", "combined (liveness)"))
    assert not paper.liveness and live.liveness
    import dataclasses
    assert dataclasses.replace(live, liveness=False) == paper


def test_the_qp_variants_differ_from_the_shipped_planner_in_the_qp_settings_alone():
    import dataclasses
    from merge_offline.tradeoff import QP_PAIRS, qp_variants
    variants = qp_variants()
    assert {n for pair in QP_PAIRS for n in pair} <= set(variants)
    shipped = variants["combined (QP as shipped)"][1]("heavy")["st_config"]
    qp_fields = {"qp_polish", "qp_eps_abs", "qp_eps_rel"}
    seen = set()
    for name, (agent, options) in variants.items():
        cfg = options("heavy")["st_config"]
        changed = {f.name for f in dataclasses.fields(cfg) if getattr(cfg, f.name) != getattr(shipped, f.name)}
        assert changed <= qp_fields and (changed or "as shipped" in name), (name, changed)
        seen.add(frozenset(changed))
    assert len(seen) == 4     # as shipped, no polish, tolerances, both
