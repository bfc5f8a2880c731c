"""Another planner in place of the ST planner by configuration alone: the `combined_gap` agent of config/graph.yaml
runs Algorithm 1 with gap_planner answering on /merge/st_plan and /merge/st_plan_from_state. The run is recorded
(as scripts/run.sh does by default), and the recording shows whose plans the supervisor arbitrated."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from graph_helpers import ROOT
from merge_recorder.mcap_io import iter_decoded, load_recording
from test_graph_equivalence import artefact  # noqa: F401  (fixture: a small untrained policy artefact)

pytestmark = pytest.mark.graph


def test_gap_planner_in_place_of_st(artefact, tmp_path):  # noqa: F811
    rec, out = tmp_path / "swap.mcap", tmp_path / "swap.json"
    cmd = [sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", "combined_gap", "--traffic", "heavy",
           "--episodes", "1", "--seed", "5", "--json", str(out), "--timeout", "240", "--record", str(rec),
           "--param", f"ddpg_policy:model_dir:={artefact}", "--deadline", "5.0",
           "--param", "supervisor_via_service:input_deadline:=3.0"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    episodes = json.loads(out.read_text())["episodes"]
    assert len(episodes) == 1 and episodes[0]["fallback_commands"] == 0 and episodes[0]["outcome"] != "unknown"

    recording = load_recording(rec)
    plans = [m for _, m in iter_decoded(recording, ["/merge/st_plan"])]
    decisions = [m for _, m in iter_decoded(recording, ["/merge/decision"])]
    assert plans and {p.planner for p in plans} == {"gap_seeking"}
    assert len(decisions) == episodes[0]["ticks"]
    # Algorithm 1 ran over the swapped planner's plans: no tick fell back for a missing "ST" plan
    # (and the terminal-state plans came from its service: none unanswered)
    missing = [(d.tick, d.rule) for d in decisions if d.rule in ("st_missing", "rl_terminal_unanswered")]
    assert not missing, f"ticks without the swapped planner's answer: {missing}\n{proc.stdout[-2000:]}"
    assert {d.controller for d in decisions} <= {"rl", "st"}
    # run_graph's default --markers offline: the scene drawn into the file after the run, one array per tick
    assert recording.counts()["/merge/markers"] == episodes[0]["ticks"]
    assert "MarkerArrays added to" in proc.stdout
