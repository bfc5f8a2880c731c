"""merge_bench_speed's bookkeeping on constructed timings (no timing is asserted: speed figures live in the
benchmark's output, not in tests), its stage split on a short real run, and its usage errors."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from merge_offline import bench_speed

ROOT = Path(__file__).resolve().parents[2]


def test_the_stage_timer_counts_each_call_and_passes_results_and_errors_through():
    class Thing:
        def work(self, x):
            if x < 0:
                raise ValueError("negative")
            return 2 * x
    thing, timer = Thing(), bench_speed.StageTimer()
    timer.wrap(thing, "work", "work")
    assert thing.work(3) == 6
    with pytest.raises(ValueError, match="negative"):
        thing.work(-1)
    assert timer.calls["work"] == 2 and timer.seconds["work"] >= 0.0
    assert Thing().work(1) == 2            # the class itself is untouched


def test_the_stage_table_splits_each_parent_into_its_parts_and_the_rest():
    timer = bench_speed.StageTimer()
    timer.seconds.update({"simulation": 3.0, "simulation: SUMO step": 1.0, "simulation: snapshot": 0.5,
                          "ST plan": 4.0, "ST plan: f-hat prediction": 0.5, "ST plan: DP": 2.0, "ST plan: QP": 1.0,
                          "Algorithm 1": 8.0, "Algorithm 1: rollout": 2.0, "Algorithm 1: rollout: policy": 1.5,
                          "Algorithm 1: terminal check": 0.5})
    timer.calls["ST plan"] = 2000
    t = bench_speed.stage_table(timer, 1000, 12.0)
    st = t["stages_ms"]
    assert t["tick_ms"] == 12.0 and t["plans_per_tick"] == 2.0
    assert st["simulation: rest"] == 1.5
    assert st["ST plan: rest"] == 0.5
    assert st["Algorithm 1: rollout: f-hat, checks"] == 0.5
    assert st["Algorithm 1: rest"] == 1.5
    assert st["episode loop: rest"] == 1.0
    assert sum(st.values()) == pytest.approx(t["tick_ms"])


def test_hops_are_taken_per_tick_from_the_arrival_times():
    ns = 10 ** 9
    seen = {("ws", 0): 1.000, ("rl", 0): 1.002, ("st", 0): 1.003, ("cmd", 0): 1.005,
            ("ws", ns // 5): 2.000, ("rl", ns // 5): 2.001}          # an incomplete tick is left out
    hops = bench_speed._hops(seen, [(0, 0.5), (ns // 5, 1.008), (2 * ns // 5, 2.5)])
    assert hops["world state -> RL plan"]["median_ms"] == pytest.approx(2.0)
    assert hops["world state -> ST plan"]["median_ms"] == pytest.approx(3.0)
    assert hops["last plan -> command"]["median_ms"] == pytest.approx(2.0)
    assert hops["command -> next tick"]["median_ms"] == pytest.approx(3.0)
    assert {v["n"] for v in hops.values()} == {1}
    assert bench_speed._fallbacks("fallback / rejected commands: 3 / 0") == 3


@pytest.mark.slow   # a benchmark run (its stage sums and kernels); the quick suite keeps the tool's other checks
def test_a_short_run_splits_the_combined_tick_into_stages_that_add_up(tmp_path):
    out = tmp_path / "speed.json"
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_speed.py"), "--episodes", "1",
                        "--json", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    import json
    res = json.loads(out.read_text())
    assert {"command", "date", "code_revision"} <= set(res)
    combined = res["stages"]["combined"]
    assert combined["plans_per_tick"] > 1.0          # the plan from x_n on every safe rollout, and from x_0
    assert sum(combined["stages_ms"].values()) == pytest.approx(combined["tick_ms"], rel=1e-9)
    assert min(combined["stages_ms"]["ST plan: DP"], combined["stages_ms"]["simulation: SUMO step"]) > 0
    assert res["stages"]["floor"]["ticks"] == combined["ticks"]   # the same episodes, replayed without the agent
    assert "combined:" in r.stdout and "floor:" in r.stdout


@pytest.mark.parametrize("args, message", [(["--episodes", "0"], "--episodes must be >= 1"),
                                           (["--baseline", "/nonexistent"], "not a built checkout"),
                                           (["--variant", "qp_polish"], "expected NAME:=VALUE, got 'qp_polish'"),
                                           (["--variant", "qp_polsh:=false"], "unknown key(s) qp_polsh"),
                                           (["--variant", "ds:=-0.1"], "'ds' must be > 0"),
                                           (["--variant", "limits:=1"], "the shared vehicle model's")])
def test_usage_errors_name_the_argument(args, message):
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_speed.py"), *args], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and message in r.stderr


def test_every_checkout_runs_in_every_round_in_a_rotated_order_and_each_baseline_gets_its_ratios(monkeypatch):
    bs = bench_speed
    speed = {"old": 2.0, "older": 1.0, "here": 4.0}
    calls = []

    def fake(tree, agents, episodes, model_dir, overrides=None):
        assert overrides is None
        calls.append(tree.name)
        return {a: {"episodes_per_s": speed[tree.name] * (1 + len(calls) / 100), "ticks": 1} for a in agents}
    monkeypatch.setattr(bs, "episodes_per_s_in", fake)
    monkeypatch.setattr(bs, "_revision", lambda tree: "rev-" + tree.name)
    out = bs.bench_side_by_side([Path("old"), Path("older")], Path("here"), 3, 3, None)
    assert calls == ["old", "older", "here", "older", "here", "old", "here", "old", "older"]
    assert [b["baseline_revision"] for b in out["baselines"]] == ["rev-old", "rev-older"]
    for b, base in zip(out["baselines"], ("old", "older")):
        assert len(b["combined"]["ratio_per_round"]) == 3
        assert b["combined"]["ratio"] == pytest.approx(speed["here"] / speed[base], rel=0.1)
    page = bs.markdown({"command": "c", "date": "d", "code_revision": "r", "machine": {"cpus": 2, "load_avg_1min": 0},
                        "first_seed": 1, "side_by_side": out})
    assert "| combined | rev-older |" in page and "| st | rev-old |" in page


def test_an_episode_start_is_not_a_tick_round_trip():
    # /clock advances a tick (0.2 s) within an episode and two across the end of one (the bridge's clock_offset); the
    # results are stamped at the tick between; 18 -> 22: a message the observer missed; 28 -> 34: an end and a missed
    # message; 34 -> 32: a clock that ran back
    ns = 10 ** 8
    values = [0, 2, 4, 8, 10, 14, 16, 18, 22, 24, 26, 28, 34, 32, 34]
    arrivals = [0.0, 0.004, 0.008, 0.020, 0.024, 0.040, 0.045, 0.050, 0.060, 0.063, 0.067, 0.070, 0.090, 0.100, 0.104]
    clock = [(v * ns, a) for v, a in zip(values, arrivals)]
    ticks, starts, left_out = bench_speed.split_clock_periods(clock, [12 * ns, 6 * ns, 30 * ns])
    assert ticks == pytest.approx([0.004, 0.004, 0.004, 0.005, 0.005, 0.003, 0.004, 0.003, 0.004])
    assert starts == pytest.approx([0.012, 0.016])
    assert left_out == 3
    # without the results no period is a start
    assert bench_speed.split_clock_periods(clock, [])[1:] == ([], 5)
    assert bench_speed.split_clock_periods([(0, 0.0)], []) == ([], [], 0)
    # the last command of an episode is followed by the next episode's start, not by a next tick
    seen = {("ws", 4 * ns): 0.008, ("rl", 4 * ns): 0.009, ("st", 4 * ns): 0.010, ("cmd", 4 * ns): 0.011,
            ("ws", 2 * ns): 0.004, ("rl", 2 * ns): 0.005, ("st", 2 * ns): 0.006, ("cmd", 2 * ns): 0.007}
    hops = bench_speed._hops(seen, [(v * ns, a) for v, a in zip(values, arrivals)])
    assert hops["command -> next tick"]["n"] == 1
    assert hops["command -> next tick"]["median_ms"] == pytest.approx(1.0)
    assert hops["world state -> RL plan"]["n"] == 2


def test_the_page_lists_every_graph_run_by_the_loops_priority():
    def run(priority, hogs, median, p99):
        return {"episodes": 3, "hogs": hogs, "loop_priority": priority, "graph_summary": "fallback / rejected "
                "commands: 0 / 0", "tick_round_trip": {"n": 300, "median_ms": median, "p99_ms": p99, "max_ms": 20.0},
                "episode_starts": {"n": 2, "median_ms": 11.0, "p99_ms": 12.0, "max_ms": 12.5},
                "every_clock_period": {"n": 302, "median_ms": median, "p99_ms": p99 + 1, "max_ms": 20.0}}
    res = {"command": "merge_bench_speed", "date": "d", "code_revision": "r", "first_seed": 1,
           "machine": {"cpus": 2, "load_avg_1min": 0.5}, "graph": run("normal", 0, 4.0, 9.0),
           "graph_priorities": [run("fifo:10", 0, 3.5, 8.5)],
           "graph_hogs": [run("normal", 2, 13.1, 26.3), run("fifo:10", 2, 5.3, 10.9)]}
    page = bench_speed.markdown(res)
    rows = [ln for ln in page.splitlines() if ln.startswith("| normal") or ln.startswith("| fifo")]
    rest = "20.00 | 11.00 / 12.50"
    assert rows == [f"| normal | 0 | 3 | 300 | 4.00 | 9.00 | {rest} | 10.00 | 0 / 0 |",
                    f"| fifo:10 | 0 | 3 | 300 | 3.50 | 8.50 | {rest} | 9.50 | 0 / 0 |",
                    f"| normal | 2 | 3 | 300 | 13.10 | 26.30 | {rest} | 27.30 | 0 / 0 |",
                    f"| fifo:10 | 2 | 3 | 300 | 5.30 | 10.90 | {rest} | 11.90 | 0 / 0 |"]


def test_a_variant_is_this_checkout_with_those_planner_parameters_in_the_same_rounds(monkeypatch):
    import dataclasses
    from merge_offline.agents import default_st_config
    bs = bench_speed
    label, overrides = bs.planner_variant("qp_polish:=false qp_eps_abs:=1e-5 qp_max_iter:=100")
    assert overrides == {"qp_polish": False, "qp_eps_abs": 1e-5, "qp_max_iter": 100}
    assert label == "qp_polish:=false qp_eps_abs:=1e-05 qp_max_iter:=100"
    installed, varied = default_st_config(), default_st_config(overrides)
    assert {f.name for f in dataclasses.fields(installed)
            if getattr(installed, f.name) != getattr(varied, f.name)} == set(overrides)
    # speeds that differ by checkout, variant and round (a round r runs at 1 + r/10 of the machine's speed)
    speed = {("old", None): 1.0, ("older", None): 0.5, ("here", None): 2.0, ("here", "qp_polish"): 3.0,
             ("here", "ds"): 4.0}
    calls = []

    def fake(tree, agents, episodes, model_dir, overrides=None):
        key = (tree.name, None if overrides is None else next(iter(overrides)))
        calls.append(key)
        r = (len(calls) - 1) // len(speed)
        return {a: {"episodes_per_s": speed[key] * (1 + r / 10) * (2 if a == "st" else 1), "ticks": 1}
                for a in agents}
    monkeypatch.setattr(bs, "episodes_per_s_in", fake)
    monkeypatch.setattr(bs, "_revision", lambda tree: "rev-" + tree.name)
    variants = [bs.planner_variant("qp_polish:=false"), bs.planner_variant("ds:=0.1")]
    out = bs.bench_side_by_side([Path("old"), Path("older")], Path("here"), 3, 3, None, variants)
    order = [("old", None), ("older", None), ("here", None), ("here", "qp_polish"), ("here", "ds")]
    assert calls == order + order[1:] + order[:1] + order[2:] + order[:2]
    a, b = out["variants"]
    assert (a["variant"], a["overrides"], b["variant"]) == ("qp_polish:=false", {"qp_polish": False}, "ds:=0.1")
    assert a["combined"]["ratio"] == pytest.approx(1.5) and b["st"]["ratio"] == pytest.approx(2.0)
    assert a["combined"]["ratio_per_round"] == pytest.approx([1.5, 1.5, 1.5])   # each round against its own
    assert [x["baseline_revision"] for x in b["against_baselines"]] == ["rev-old", "rev-older"]
    assert b["against_baselines"][1]["combined"]["ratio"] == pytest.approx(8.0)
    assert out["baselines"][1]["combined"]["ratio"] == pytest.approx(4.0)       # this revision against rev-older
    page = bs.markdown({"command": "c", "date": "d", "code_revision": "r", "machine": {"cpus": 2, "load_avg_1min": 0},
                        "first_seed": 1, "side_by_side": out})
    assert "| combined | `qp_polish:=false` | 2.20 | 3.30 | x1.50 | x1.50, x1.50, x1.50 |" in page
    assert "| combined | `ds:=0.1` | 0.55 | 4.40 | x8.00 | x8.00, x8.00, x8.00 |" in page   # against rev-older
    assert "## Against earlier revisions" in page and "every checkout and variant ran" in page
    assert page.startswith("# Episodes per second, side by side")   # a page without stages or graph runs
    out["baselines"], out["variants"] = [], [{**v, "against_baselines": []} for v in out["variants"]]
    page = bs.markdown({"command": "c", "date": "d", "code_revision": "r", "machine": {"cpus": 2, "load_avg_1min": 0},
                        "first_seed": 1, "side_by_side": out})
    assert "## Against earlier revisions" not in page and "`ds:=0.1`" in page and "against rev-" not in page


@pytest.mark.parametrize("text, message", [("ds:=0.1 ds:=0.2", "'ds' is given twice"),
                                           ("ds:=[1", "is not YAML"), ("d_c:=!!float", "is not YAML"),
                                           ("qp_polish:=true", "the installed planner's value already"),
                                           ("prediction:=1", "the shared vehicle model's"),
                                           ("publish_command:=true", "the node's, not its planner's"), ("", "no NAME")])
def test_a_variant_that_would_measure_something_else_is_refused(text, message):
    with pytest.raises(bench_speed.ConfigError, match=re.escape(message)):
        bench_speed.planner_variant(text)


@pytest.mark.slow   # an episode in a fresh process
def test_a_variants_episodes_run_with_its_parameters():
    # episodes_per_s_in refuses a result whose planner did not report the variant's parameters back
    from merge_offline.agents import default_model_dir
    _, overrides = bench_speed.planner_variant("qp_polish:=false")
    res = bench_speed.episodes_per_s_in(ROOT, ("st", "combined"), 1, default_model_dir("heavy"), overrides)
    assert set(res) == {"st", "combined"}
    assert all(r["episodes_per_s"] > 0 and r["ticks"] > 0 for r in res.values())
