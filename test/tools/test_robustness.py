"""merge_robustness (merge_offline.robustness) on a small grid: the report's sections, paired rows and targets; every
cell cached and served again on the next run; a run that stops at its budget resumes; a corrupt cache file is said
and evaluated again; bad arguments are usage errors."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from merge_offline.robustness import main

SEED = "10950000"   # validation: a test may look, the report's own default is the test range


@pytest.fixture(autouse=True)
def own_traffic_file_variable(monkeypatch):
    """main() points MERGE_TRAFFIC_FILE at the IDM and unseen models for its workers: not for later tests."""
    from sumo_bridge.scenario import TRAFFIC_FILE_ENV
    monkeypatch.setenv(TRAFFIC_FILE_ENV, "")


def robustness(tmp_path: Path, *args: str) -> int:
    return main(["--episodes", "1", "--seed", SEED, "--workers", "1", "--traffic", "heavy",
                 "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "robustness.md"),
                 "--json", str(tmp_path / "robustness.json"), *args])


def results(doc: dict) -> list[dict]:
    """A report's cells without what differs between two evaluations of the same cell (its wall time)."""
    return [{**c, "summary": {k: v for k, v in c["summary"].items() if k != "wall_s"}} for c in doc["cells"]]


def test_the_report_is_written_from_cached_cells_and_resumes(tmp_path, capsys):
    # a budget of 0 minutes: one cell is evaluated (every run makes progress), the rest are left
    assert robustness(tmp_path, "--budget-min", "0") == 0
    assert "7 of 8 cells left (budget reached): run the same command again to resume" in capsys.readouterr().out
    assert not (tmp_path / "robustness.md").exists()
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1

    assert robustness(tmp_path) == 0
    assert "robustness: 1 cells cached, 7 to evaluate" in capsys.readouterr().out
    text = (tmp_path / "robustness.md").read_text()
    for heading in ("## By traffic (perfect sensor)", "## By sensor noise (the paper's five models)",
                    "## Targets of the product's combined agent"):
        assert heading in text
    for row in ("| heavy | st |", "| heavy | rl |", "| heavy | combined (paper) |", "| heavy | combined (product) |",
                "| heavy, moderate | st |", "| heavy, strong | combined (product) |"):
        assert row in text
    doc = json.loads((tmp_path / "robustness.json").read_text())
    assert doc["provenance"]["code_revision"] and len(doc["cells"]) == 8
    product = [c for c in doc["cells"] if c["cell"]["agent"] == "combined (product)"]
    assert len(product) == 3 and all(c["targets"] for c in product)
    assert {c["cell"]["sensor"] for c in doc["cells"]} == {"perfect", "moderate", "strong"}

    # every cell is cached now: a corrupt one is said and evaluated again, the others are served
    victim = sorted((tmp_path / "cache").glob("st-heavy-perfect-*.json"))[0]
    victim.write_text("{not json")
    assert robustness(tmp_path) == 0
    out = capsys.readouterr()
    assert f"cached cell {victim} is unreadable" in out.err
    assert "robustness: 7 cells cached, 1 to evaluate" in out.out
    assert results(json.loads((tmp_path / "robustness.json").read_text())) == results(doc)   # the same episodes


@pytest.mark.parametrize("args, named", [
    (["--sections", "traffic,weather"], "unknown section(s) weather"),
    (["--traffic", "heavy,nosuch"], "unknown traffic model(s) nosuch; known: heavy"),
])
def test_bad_arguments_are_usage_errors(tmp_path, capsys, args, named):
    assert robustness(tmp_path, *args) == 2
    assert named in capsys.readouterr().err


def _cell(outcomes: list[str], ttm: float) -> dict:
    """A cached cell of constructed episodes (seeds 0..): its rates and per-episode rows, what targets() reads."""
    from merge_offline.robustness import EPISODE_FIELDS
    rows = [{"seed": i, "outcome": o, "mean_abs_jerk": 0.5, "time_to_merge": ttm + 0.01 * i if o == "merged" else None,
             "imposed_max_brake": 0.0, "hard_braking_cars": 0} for i, o in enumerate(outcomes)]
    return {"crash_rate": outcomes.count("crashed") / len(outcomes),
            "timeout_rate": outcomes.count("timed_out") / len(outcomes),
            "per_episode": [[r[k] for k in EPISODE_FIELDS] for r in rows]}


@pytest.mark.parametrize("section", ["traffic", "noise"])
def test_every_cell_holds_the_crash_timeout_and_time_to_merge_targets(section):
    from merge_offline.robustness import compare_to_st, targets
    st = _cell(["merged"] * 20, 20.0)
    for product, missed in ((_cell(["merged"] * 20, 20.0), set()),
                            (_cell(["crashed"] + ["merged"] * 19, 20.0),
                             {"0 crashes where ST has none"} | ({"no crash that ST avoids on the same seed"}
                                                                if section == "noise" else set())),
                            (_cell(["timed_out"] + ["merged"] * 19, 20.0), {"0 timeouts where ST has none"}),
                            (_cell(["merged"] * 20, 25.0), {"time to merge not worse than ST's (paired 95% CI)"})):
        got = targets(section, product, st, compare_to_st(product, st))
        assert {what for what, met in got if not met} == missed
        assert ("no crash that ST avoids on the same seed" in dict(got)) == (section == "noise")
