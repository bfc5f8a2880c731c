"""merge_robustness (merge_offline.robustness) on a small grid: the report's sections, paired rows and targets; every
cell cached and served again on the next run; a run that stops at its budget resumes; a corrupt cache file is said
and evaluated again; bad arguments are usage errors."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SEED = "10950000"   # validation: a test may look, the report's own default is the test range


def robustness(tmp_path: Path, *args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "scripts" / "robustness.py"), "--episodes", "1", "--seed", SEED,
           "--workers", "1", "--traffic", "heavy,crawl", "--cache", str(tmp_path / "cache"),
           "--out", str(tmp_path / "robustness.md"), "--json", str(tmp_path / "robustness.json"), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_the_report_is_written_from_cached_cells_and_resumes(tmp_path):
    # a budget of 0 minutes: one cell is started (the budget is checked before each), the rest are left
    first = robustness(tmp_path, "--budget-min", "0", "--sections", "traffic")
    assert first.returncode == 0, first.stderr[-3000:]
    assert "cells left (budget reached): run the same command again to resume" in first.stdout
    assert not (tmp_path / "robustness.md").exists()
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1

    full = robustness(tmp_path)
    assert full.returncode == 0, full.stderr[-3000:]
    assert "robustness: 1 cells cached, 11 to evaluate" in full.stdout
    text = (tmp_path / "robustness.md").read_text()
    for heading in ("## By traffic (perfect sensor)", "## By sensor noise (the paper's five models)",
                    "## Targets of the product's combined agent"):
        assert heading in text
    for row in ("| heavy | st |", "| crawl | combined (product) |", "| heavy, strong | combined (product) |"):
        assert row in text
    assert "| crawl, moderate |" not in text          # noise on the paper's models only
    doc = json.loads((tmp_path / "robustness.json").read_text())
    assert doc["provenance"]["code_revision"] and len(doc["cells"]) == 12
    product = [c for c in doc["cells"] if c["cell"]["agent"] == "combined (product)"]
    assert all(c["targets"] for c in product)
    # crawl: no shipped policy fits, so the product's agent is ST alone, episode for episode
    crawl = next(c for c in product if c["cell"]["traffic"] == "crawl")
    assert crawl["vs_st"]["mean_abs_jerk"]["mean"] == 0.0 and crawl["vs_st"]["time_to_merge"]["mean"] == 0.0

    # every cell is cached now: a corrupt one is said and evaluated again, the others are served
    victim = sorted((tmp_path / "cache").glob("st-heavy-perfect-*.json"))[0]
    victim.write_text("{not json")
    again = robustness(tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    assert f"cached cell {victim} is unreadable" in again.stderr
    assert "robustness: 11 cells cached, 1 to evaluate" in again.stdout
    assert results(json.loads((tmp_path / "robustness.json").read_text())) == results(doc)   # the same episodes


def results(doc: dict) -> list[dict]:
    """A report's cells without what differs between two evaluations of the same cell (its wall time)."""
    return [{**c, "summary": {k: v for k, v in c["summary"].items() if k != "wall_s"}} for c in doc["cells"]]


@pytest.mark.parametrize("args, named", [
    (["--sections", "traffic,weather"], "unknown section(s) weather"),
    (["--traffic", "heavy,nosuch"], "unknown traffic model(s) nosuch"),
])
def test_bad_arguments_are_usage_errors(tmp_path, args, named):
    proc = robustness(tmp_path, *args, timeout=120)
    assert proc.returncode == 2 and named in proc.stderr, proc.stderr[-2000:]
