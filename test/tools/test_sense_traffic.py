"""merge_sense_traffic: what the traffic switch senses and chooses per traffic model, and its refusal of the test
range (the switch's tolerances are chosen on its output)."""
from __future__ import annotations

import json

import pytest

from merge_offline.sense_traffic import main


@pytest.fixture(autouse=True)
def own_traffic_file_variable(monkeypatch):
    """main() points MERGE_TRAFFIC_FILE at the IDM and unseen models for its simulation: not for later tests."""
    from sumo_bridge.scenario import TRAFFIC_FILE_ENV
    monkeypatch.setenv(TRAFFIC_FILE_ENV, "")


def test_the_estimate_and_the_choice_per_traffic_model(tmp_path, capsys):
    out = tmp_path / "sensed.json"
    assert main(["--episodes", "2", "--traffic", "heavy,dense_fast", "--ticks", "0,5", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["provenance"]["code_revision"] and doc["ticks"] == [0, 5]
    heavy, fast = doc["traffic"]["heavy"]["5"], doc["traffic"]["dense_fast"]["5"]
    assert heavy["speed_p5_p50_p95"] == [7.0, 7.0, 7.0] and 1.2 <= heavy["headway_p5_p50_p95"][1] <= 2.0
    assert heavy["chosen"] == {"heavy": 1.0} and fast["chosen"] == {"none": 1.0}
    assert "| dense_fast | 5 |" in capsys.readouterr().out


def test_the_test_range_is_refused(capsys):
    try:
        main(["--episodes", "1", "--seed", "40000000"])
    except SystemExit as exc:
        assert exc.code == 2
    else:
        raise AssertionError("the test range was not refused")
    assert "decisions look at the validation range" in capsys.readouterr().err
