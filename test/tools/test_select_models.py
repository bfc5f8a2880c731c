"""merge_offline.selection (scripts/select_models.py): the best seed by the held-out final evaluation is shipped; the
shipped model competes with new runs even when its own run folder is gone (runs/ is not kept in git)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from merge_offline import selection as select_models

ROOT = Path(__file__).resolve().parents[2]


def fake_run(runs: Path, seed: int, crash: float, ttm: float) -> None:
    """A finished run folder whose artefact is the shipped heavy actor, with the given final evaluation."""
    run = runs / f"heavy-ddpg-s{seed}"
    shutil.copytree(ROOT / "models" / "heavy", run / "artefact")
    meta = json.loads((run / "artefact" / "metadata.json").read_text())
    meta["seed"] = seed   # not covered by the weights hash
    del meta["traffic_signature"]   # as a run trained before artefacts recorded it
    (run / "artefact" / "metadata.json").write_text(json.dumps(meta))
    final = {"episodes": 200, "merge_rate": 1 - crash, "crash_rate": crash, "timeout_rate": 0.0,
             "time_to_merge": ttm, "mean_abs_jerk": 0.5}
    (run / "final_eval.json").write_text(json.dumps(final))
    (run / "run_summary.json").write_text(json.dumps({"run": run.name, "steps": 100, "final_eval": final}))


def chosen(models: Path) -> tuple[str, dict]:
    sel = json.loads((models / "heavy" / "selection.json").read_text())
    return sel["chosen"], {c["run"]: c.get("available", True) for c in sel["candidates"]}


def test_shipped_model_competes_with_new_runs(tmp_path):
    runs, models = tmp_path / "runs", tmp_path / "models"
    shutil.copytree(ROOT / "models" / "heavy", models / "heavy")
    shipped = chosen(models)[0]
    fake_run(runs, 7, crash=0.30, ttm=20.0)   # worse than the shipped model (0 crashes in its record)
    assert select_models.main(["--runs", str(runs), "--models", str(models), "--traffic", "heavy"]) == 0
    name, avail = chosen(models)
    assert name == shipped and avail[shipped] and avail["heavy-ddpg-s7"]
    fake_run(runs, 8, crash=0.0, ttm=10.0)     # better: shipped; the earlier model has no files left to ship
    select_models.main(["--runs", str(runs), "--models", str(models), "--traffic", "heavy"])
    name, _ = chosen(models)
    assert name == "heavy-ddpg-s8"
    shipped_meta = json.loads((models / "heavy" / "metadata.json").read_text())
    assert shipped_meta["seed"] == 8
    # shipped with the training traffic the switch needs, from the traffic model it names
    assert shipped_meta["traffic_signature"] == {"speed": 7.0, "headway_min": 1.2, "headway_max": 2.0}
    shutil.rmtree(runs / "heavy-ddpg-s8")
    select_models.main(["--runs", str(runs), "--models", str(models), "--traffic", "heavy"])
    name, avail = chosen(models)
    assert name == "heavy-ddpg-s8" and avail[shipped] is False and avail["heavy-ddpg-s8"]
    assert "heavy" in (models / "README.md").read_text()


def test_a_new_recipe_replaces_the_shipped_model_and_its_record(tmp_path, capsys):
    runs, models = tmp_path / "runs", tmp_path / "models"
    (runs / "heavy-ddpg-s9").mkdir(parents=True)   # still training: named as skipped, not shipped
    (runs / "heavy-ddpg-s9" / "final_eval.json").write_text("{}")
    shutil.copytree(ROOT / "models" / "heavy", models / "heavy")
    shipped = chosen(models)[0]
    fake_run(runs, 7, crash=0.30, ttm=20.0)   # worse than the shipped model, but the only run of the new recipe
    assert select_models.main(["--runs", str(runs), "--models", str(models), "--traffic", "heavy",
                               "--new-recipe"]) == 0
    name, avail = chosen(models)
    assert name == "heavy-ddpg-s7" and set(avail) == {"heavy-ddpg-s7"} and shipped != name
    assert "heavy-ddpg-s9: skipped, unfinished" in capsys.readouterr().out


def test_eval_episodes_scores_on_a_fresh_held_out_evaluation_and_caches_it(tmp_path):
    runs, models = tmp_path / "runs", tmp_path / "models"
    fake_run(runs, 7, crash=0.0, ttm=10.0)    # its final_eval.json claims a 10 s merge
    fake_run(runs, 8, crash=0.0, ttm=30.0)
    (runs / "heavy-ddpg-s7" / "config.yaml").write_text("eval_seed_base: 10000000\n")
    args = ["--runs", str(runs), "--models", str(models), "--traffic", "heavy", "--new-recipe", "--eval-episodes",
            "3", "--workers", "1"]
    assert select_models.main(args) == 0
    sel = json.loads((models / "heavy" / "selection.json").read_text())
    by_run = {c["run"]: c for c in sel["candidates"]}
    assert all(c["eval_episodes"] == 3 for c in by_run.values()) and "selection_eval_n3" in sel["rule"]
    # the same actor in both runs: the same real evaluation, not the claimed 10 s; the tie goes to the lower seed
    assert by_run["heavy-ddpg-s7"]["time_to_merge"] == by_run["heavy-ddpg-s8"]["time_to_merge"] > 15.0
    assert sel["chosen"] == "heavy-ddpg-s7" and (models / "heavy" / "selection_eval_n3.json").is_file()
    cache = runs / "heavy-ddpg-s7" / "selection_eval_n3.json"
    assert json.loads(cache.read_text())["seeds"] == "10000000..10000002"
    cache.write_text(json.dumps({**json.loads(cache.read_text()), "crash_rate": 1.0}))   # the cache is what counts
    assert select_models.main(args) == 0
    assert json.loads((models / "heavy" / "selection.json").read_text())["chosen"] == "heavy-ddpg-s8"


def test_combined_episodes_ranks_by_algorithm1_against_st_within_the_rl_target(tmp_path):
    runs, models = tmp_path / "runs", tmp_path / "models"
    fake_run(runs, 7, crash=0.0, ttm=20.0)
    fake_run(runs, 8, crash=0.0, ttm=20.0)
    args = ["--runs", str(runs), "--models", str(models), "--traffic", "heavy", "--new-recipe", "--eval-episodes",
            "2", "--combined-episodes", "2", "--workers", "1"]
    assert select_models.main(args) == 0
    sel = json.loads((models / "heavy" / "selection.json").read_text())
    c7 = next(c for c in sel["candidates"] if c["run"] == "heavy-ddpg-s7")
    assert c7["combined_episodes"] == 2 and c7["st_mean_abs_jerk"] > 0 and "Algorithm 1" in sel["rule"]
    assert c7["score"][0] == 0 and c7["score"][3] == pytest.approx(c7["combined_mean_abs_jerk"] / c7["st_mean_abs_jerk"]
                                           + c7["combined_time_to_merge"] / c7["st_time_to_merge"])
    assert sel["chosen"] == "heavy-ddpg-s7"          # the same actor twice: the lower seed
    # seed 7's combined agent now worse against ST (cache edited): seed 8 wins
    cache = runs / "heavy-ddpg-s7" / "selection_combined_n2.json"
    cache.write_text(json.dumps({**json.loads(cache.read_text()), "mean_abs_jerk": 99.0}))
    assert select_models.main(args) == 0
    assert json.loads((models / "heavy" / "selection.json").read_text())["chosen"] == "heavy-ddpg-s8"
    # an RL policy above the 1% target loses whatever its combined agent does
    ev = runs / "heavy-ddpg-s8" / "selection_eval_n2.json"
    ev.write_text(json.dumps({**json.loads(ev.read_text()), "crash_rate": 0.5}))
    assert select_models.main(args) == 0
    assert json.loads((models / "heavy" / "selection.json").read_text())["chosen"] == "heavy-ddpg-s7"
    # a missed target outranks the balance: s7's combined agent is now far smoother than ST, but s7's policy
    # alone merges later than ST; s8 (back within every target) wins
    cache.write_text(json.dumps({**json.loads(cache.read_text()), "mean_abs_jerk": 0.01}))
    ev.write_text(json.dumps({**json.loads(ev.read_text()), "crash_rate": 0.0}))
    ev7 = runs / "heavy-ddpg-s7" / "selection_eval_n2.json"
    ev7.write_text(json.dumps({**json.loads(ev7.read_text()), "time_to_merge": 99.0}))
    assert select_models.main(args) == 0
    sel = json.loads((models / "heavy" / "selection.json").read_text())
    scores = {c["run"]: c["score"] for c in sel["candidates"]}
    assert sel["chosen"] == "heavy-ddpg-s8" and scores["heavy-ddpg-s7"][0] == 1 and scores["heavy-ddpg-s8"][0] == 0
    assert scores["heavy-ddpg-s7"][3] < scores["heavy-ddpg-s8"][3]
    assert len(list(runs.glob("st_reference_heavy_*_n2.json"))) == 1   # ST evaluated once, then cached
    with pytest.raises(SystemExit):
        select_models.main([a for a in args if a != "--new-recipe"])
