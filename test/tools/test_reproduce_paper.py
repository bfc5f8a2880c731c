"""scripts/reproduce_paper.py end to end on 2 episodes per cell: three tables, every cell beside the paper's value,
cells cached per weights so that a second run reuses them."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from merge_offline.paper_tables import code_hash, planner_hash

ROOT = Path(__file__).resolve().parents[2]


def test_tables_from_cached_cells(tmp_path):
    out, cache = tmp_path / "tables.md", tmp_path / "cache"
    cmd = [sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"), "--episodes", "2", "--workers", "1",
           "--seed", "10000000",   # the validation range: CI does not look at the test range
           "--out", str(out), "--cache", str(cache)]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stdout + first.stderr
    text = out.read_text()
    assert text.count("## Table") == 3 and "2 episodes per cell" in text
    cells = sorted(p.name for p in cache.glob("*.json"))
    assert len(cells) == 5 + 9 + 9   # ST once per traffic model; RL and combined per (traffic, trained on)
    assert all(json.loads((cache / c).read_text())["workers"] == 1 for c in cells)
    # ST and combined cells are keyed by the planner configuration too (a changed default is evaluated afresh)
    assert len({planner_hash("st"), planner_hash("combined")}) == 2 and planner_hash("rl") == ""
    assert all(f"-p{planner_hash(c.split('-')[0])}-" in c for c in cells if not c.startswith("rl-"))
    # ... and by the code that runs the agents; each records its revision and its episodes for the paired rows
    code = code_hash()
    assert all(f"-c{code}-" in c for c in cells)
    cell = json.loads((cache / next(c for c in cells if c.startswith("combined-"))).read_text())
    assert cell["code_sha256"] == code and cell["code_revision"] and [e[0] for e in cell["per_episode"]] == \
        [10000000, 10000001]
    assert text.count("mean abs jerk - ST's, paired") == 10 and text.count("where all three merged") == 10
    # (paper) values sit beside ours: heavy's ST crash rate cell
    assert "(0.0%)" in text and "| heavy | crash rate |" in text
    # the JSON beside the tables: their provenance (the date is in the page too) and every cell's figures
    made = json.loads(out.with_suffix(".json").read_text())
    assert made["command"].startswith("reproduce_paper.py --episodes 2") and made["date"] in text
    assert made["code_revision"] in text and made["code_sha256"] == code and made["seeds"] == [10000000, 10000001]
    assert len(made["cells"]) == 23 and all("per_episode" not in c and "crash_rate" in c for c in made["cells"])
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0 and "crash" not in second.stdout.split("wrote")[0]   # nothing re-evaluated


def test_the_code_hash_changes_with_any_source_or_config_file(tmp_path, monkeypatch):
    pkg = tmp_path / "fake_agent_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "planner.py").write_text("W5 = 10.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = code_hash(("fake_agent_pkg",))
    assert code_hash(("fake_agent_pkg",)) == before
    (pkg / "planner.py").write_text("W5 = 11.0\n")
    assert code_hash(("fake_agent_pkg",)) != before
