"""Drivers as data: a traffic model names its car-following model (SUMO's Krauss or IDM, with its parameters) and
the drivers' imperfections (Krauss's sigma, a decision interval, a spread of desired speeds), validated like the
rest of the YAML; each changes how the highway cars drive, deterministically for a seed, and leaves every other draw
of the episode (the cars' placement, the ego's start) as it was."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from merge_world.config import ConfigError, from_dict
from sumo_bridge.scenario import DriverParams, TrafficModel, load_traffic_models

ROOT = Path(__file__).resolve().parents[2]
IDM_FILE = ROOT / "src" / "sumo_bridge" / "config" / "traffic_models_idm.yaml"
SEED = 10_000_321
TICKS = 60


def heavy(**driver) -> TrafficModel:
    m = load_traffic_models()["heavy"]
    return dataclasses.replace(m, name="heavy_" + "_".join(driver) if driver else "heavy",
                               driver=dataclasses.replace(m.driver, **driver))


def drive(sim, model: TrafficModel, seed: int = SEED, ticks: int = TICKS):
    """The highway cars' (id -> speeds per tick) and the first snapshot, with the ego holding its speed (jerk 0)."""
    snap = sim.reset(model, seed)
    first = snap
    speeds: dict[str, list[float]] = {}
    for _ in range(ticks):
        for c in snap.others:
            speeds.setdefault(c.id, []).append(c.speed)
        res = sim.step(0.0)
        snap = res.snapshot
        if res.done:
            break
    return speeds, first


def same_placement(a, b) -> bool:
    """The same cars, placed from the same draws: at tick 0 they have driven one step under their own model (the
    reset's step B), so their fronts differ by less than that step's distance."""
    return [c.id for c in a.others] == [c.id for c in b.others] and \
        all(abs(x.s - y.s) < 0.2 * 7.0 for x, y in zip(a.others, b.others)) and a.ego.speed == b.ego.speed


def mean_speed(speeds) -> float:
    return float(np.mean([v for vs in speeds.values() for v in vs]))


@pytest.mark.parametrize("body, message", [
    ({"model": "wiedemann"}, "model must be one of krauss, idm"),
    ({"model": "idm", "sigma": 0.5}, "sigma is Krauss's imperfection"),
    ({"delta": 2.0}, "delta is an IDM parameter"),
    ({"model": "idm", "stepping": 0.0}, "stepping must be in (0, 1] s"),
    ({"action_step": -0.2}, "action_step must be in [0, 5] s"),
    ({"speed_dev": 0.9}, "speed_dev must be in [0, 0.5]"),
    ({"reaction": 1.0}, "unknown key(s) reaction"),
])
def test_a_bad_driver_is_refused_naming_the_field(body, message):
    with pytest.raises(ConfigError) as e:
        from_dict(TrafficModel, {"name": "mine", "headway_min": 1.2, "headway_max": 2.0, "speed": 7.0,
                                 "driver": body}, "traffic_models.mine")
    assert "traffic_models.mine" in str(e.value) and message in str(e.value)


def test_the_krauss_default_is_what_the_paper_models_say():
    assert DriverParams().model == "krauss"
    assert {m.driver.model for m in load_traffic_models().values()} == {"krauss"}


def test_the_shipped_idm_file_holds_the_five_paper_models_under_the_idm():
    idm = load_traffic_models(extra=IDM_FILE)
    shipped = load_traffic_models()
    for name in ("heavy", "medium", "low", "moderate", "fast"):
        a, b = shipped[name], idm[name + "_idm"]
        assert b.driver.model == "idm"
        assert (a.headway_min, a.headway_max, a.speed) == (b.headway_min, b.headway_max, b.speed)
        assert (a.driver.tau, a.driver.min_gap, a.driver.accel, a.driver.decel) == \
               (b.driver.tau, b.driver.min_gap, b.driver.accel, b.driver.decel)


def test_the_idm_drives_the_same_traffic_differently_and_deterministically(sim):
    krauss, k0 = drive(sim, heavy())
    idm, i0 = drive(sim, heavy(model="idm"))
    again, _ = drive(sim, heavy(model="idm"))
    assert same_placement(k0, i0)
    assert idm == again
    # Krauss carries 1.2 s headways at the model's speed; the IDM wants s0 + v T + v dv / (2 sqrt(a b)) and more at
    # its desired speed (its free-road term vanishes there), so its drivers slow down in this dense stream
    assert mean_speed(krauss) > 6.8
    assert mean_speed(idm) < mean_speed(krauss) - 0.3


def test_a_longer_decision_interval_changes_the_drivers_and_nothing_else(sim):
    base, b0 = drive(sim, heavy())
    slow, s0 = drive(sim, heavy(action_step=0.6))
    assert same_placement(b0, s0)
    assert slow != base
    assert slow == drive(sim, heavy(action_step=0.6))[0]


def test_a_spread_of_desired_speeds_leaves_the_other_draws_as_they_were(sim):
    base, b0 = drive(sim, heavy())
    spread, s0 = drive(sim, heavy(speed_dev=0.15))
    assert same_placement(b0, s0)      # the platoon's draws and the ego's are unchanged
    assert spread == drive(sim, heavy(speed_dev=0.15))[0]
    # a car departs at its own desired speed where that is below the model's, and accelerates towards it where it
    # is above: one tick later the speeds spread both ways, where Krauss's drivers all keep the model's
    first = [vs[0] for vs in spread.values()]
    assert min(first) < 6.5 and max(first) > 7.5
    assert np.ptp([vs[0] for vs in base.values()]) < 1e-6


def test_an_action_step_off_the_tick_is_refused_before_the_episode(sim):
    with pytest.raises(ConfigError, match=r"heavy_action_step\.driver\.action_step \(0\.3 s\) must be a multiple"):
        sim.reset(heavy(action_step=0.3), SEED)


def test_an_idm_traffic_model_is_evaluated_from_a_users_file(tmp_path):
    out = tmp_path / "eval.json"
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--agent", "st", "--traffic",
                        "heavy_idm", "--traffic-file", str(IDM_FILE), "--episodes", "2", "--seed", str(SEED),
                        "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    import json
    res = json.loads(out.read_text())
    text = json.dumps(res)
    assert "heavy_idm" in text and '"merged"' in text
