"""merge_launch.soak at its smallest: the product's recorded graph for a few episodes, every check run and passed."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest


@pytest.mark.slow
@pytest.mark.graph
def test_a_short_soak_passes_every_check_and_records_its_provenance(tmp_path):
    out = tmp_path / "soak.json"
    # three episodes hold the first-episode allocations, not a leak: the growth bound is the long soak's to hold
    run = subprocess.run([sys.executable, "-m", "merge_launch.soak", "--episodes", "3", "--warmup", "0",
                          "--sample-period", "1", "--max-growth", "1.0", "--out-dir", str(tmp_path / "soak"),
                          "--json", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    res = json.loads(out.read_text())
    assert res["agent"] == "product" and res["episodes"] == 3, res
    assert {c["name"] for c in res["checks"]} >= {"rss growth", "no leaked processes", "no leaked shared memory",
                                                 "runner got every result",
                                                 "every episode recorded and its metrics recomputed"}, res["checks"]
    assert all(c["pass"] for c in res["checks"]), res["checks"]
    assert res["rss_growth"], "no node process was sampled"
    assert res["graph_summary"]["merge_rate"] == 1.0, res["graph_summary"]
    assert res["command"] and res["code_revision"] and res["date"], "no provenance"


@pytest.mark.parametrize("args,message", [(["--agent", "bogus"], "invalid choice: 'bogus'"),
                                          (["--episodes", "0"], "must be >= 1")])
def test_a_bad_argument_is_a_usage_error_that_names_it(tmp_path, args, message):
    run = subprocess.run([sys.executable, "-m", "merge_launch.soak", "--out-dir", str(tmp_path), *args],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and message in run.stderr, (run.returncode, run.stderr[-2000:])
