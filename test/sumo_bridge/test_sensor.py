"""The bridge's sensor model: seeded noise on the highway cars' position, speed and acceleration, a latency in ticks
and dropped detections, applied to what the agent sees and never to the simulation's truth or the episode's
metrics; validated like the other config files."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from merge_world.config import ConfigError, from_dict
from merge_world.scenes import make_snapshot
from merge_world.world import validate_snapshot
from sumo_bridge.sensor import Sensor, SensorModel, load_sensor_models, sensor_model
from sumo_bridge.simulation import MergeSimulation

ROOT = Path(__file__).resolve().parents[2]
SEED = 10_000_777


def truth_at(tick: int, n: int = 40):
    """A world with n highway cars 5 m apart within 110 m of the ego (the truth lists only cars in the sensor
    range), everyone at 7 m/s and moved 0.05 m a tick (a constructed scene: enough to tell the ticks apart)."""
    snap = make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(10.0 + 5.0 * i + 0.05 * tick, 7.0) for i in range(n)])
    return dataclasses.replace(snap, tick=tick, time=0.2 * tick)


def run(model: SensorModel, ticks: int = 6, seed: int = 1, n: int = 40):
    sensor = Sensor(model)
    sensor.reset(np.random.default_rng(seed))
    return [sensor.observe(truth_at(t, n)) for t in range(ticks)]


def test_perfect_sensing_is_the_truth_itself():
    truth = truth_at(3)
    sensor = Sensor(sensor_model("perfect"))
    sensor.reset(np.random.default_rng(0))
    assert sensor.observe(truth) is truth


def test_latency_shows_the_cars_as_they_were_that_many_ticks_ago_and_the_ego_as_it_is():
    seen = run(SensorModel(latency_ticks=2), ticks=5)
    for t, obs in enumerate(seen):
        old = truth_at(max(t - 2, 0))
        assert [c.s for c in obs.others] == [c.s for c in old.others]
        assert obs.ego == truth_at(t).ego and obs.tick == t


def test_noise_has_the_configured_spread_and_no_bias():
    obs = run(SensorModel(position_sd=0.5, speed_sd=0.3, accel_sd=0.8), ticks=50, n=40)
    ds = np.array([c.s - {t.id: t for t in truth_at(k).others}[c.id].s for k, o in enumerate(obs) for c in o.others])
    dv = np.array([c.speed - 7.0 for o in obs for c in o.others])
    da = np.array([c.accel for o in obs for c in o.others])
    assert ds.size == 2000
    for x, sd in ((ds, 0.5), (dv, 0.3), (da, 0.8)):
        assert abs(x.mean()) < 4 * sd / np.sqrt(x.size) and abs(x.std() / sd - 1) < 0.08
    truth = {t.id: t for t in truth_at(0).others}
    assert all(abs((c.x - c.s) - (truth[c.id].x - truth[c.id].s)) < 1e-9 for c in obs[0].others)   # x with s


def test_drops_are_independent_with_the_configured_rate_and_the_rest_stay_sorted_and_valid():
    obs = run(SensorModel(drop_prob=0.2, position_sd=3.0, speed_sd=5.0), ticks=50, n=40)
    kept = np.array([len(o.others) for o in obs])
    assert abs(kept.sum() / 2000 - 0.8) < 4 * np.sqrt(0.16 / 2000)
    assert len(set(kept)) > 3                                    # not the same cars every tick
    for o in obs:
        assert [c.s for c in o.others] == sorted(c.s for c in o.others)
        assert min(c.speed for c in o.others) >= 0.0
        validate_snapshot(o)


def test_no_car_is_reported_beyond_the_sensor_range_of_the_ego_as_it_is_now():
    """Latency and noise move cars; the sensor still reports only what is within its range of the current ego (the
    graph's input guard drops a world state that lists a car beyond it)."""
    sensor = Sensor(SensorModel(position_sd=3.0))
    sensor.reset(np.random.default_rng(3))
    edge = make_snapshot(ego_s=100.0, cars=[(100.0 + 120.0 + 0.1 * i, 7.0) for i in range(40)])   # 120-124 m ahead
    assert all((c.x - edge.ego.x) ** 2 + (c.y - edge.ego.y) ** 2 <= edge.sensor_range ** 2 for c in edge.others)
    seen = sensor.observe(edge)
    assert all((c.x - seen.ego.x) ** 2 + (c.y - seen.ego.y) ** 2 <= seen.sensor_range ** 2 for c in seen.others)
    assert 5 < len(seen.others) < 40        # the noise moved some past the range and left others within it


def test_the_same_seed_sees_the_same_and_another_seed_does_not():
    m = load_sensor_models()["strong"]
    assert run(m, seed=5) == run(m, seed=5)
    assert run(m, seed=5) != run(m, seed=6)


@pytest.mark.parametrize("body, message", [({"position_sd": -1.0}, "position_sd"), ({"drop_prob": 1.0}, "drop_prob"),
                                           ({"latency_ticks": 51}, "latency_ticks"), ({"delay": 1}, "unknown key")])
def test_a_bad_sensor_model_is_refused_naming_the_field(body, message):
    with pytest.raises(ConfigError, match=message):
        from_dict(SensorModel, body, "sensor_models.mine")


def test_an_unknown_sensor_model_is_named_with_the_known_ones():
    with pytest.raises(ConfigError, match="unknown sensor model 'foggy'; known: perfect, moderate, strong"):
        sensor_model("foggy")


def test_the_noise_never_reaches_the_truth_or_the_metrics():
    """The same commands under perfect and strong sensing: the same truth and the same metrics, tick by tick, while
    what the agent was shown differs."""
    commands = [1.0, 0.5, 0.0, -0.5] * 20
    runs = {}
    for name in ("perfect", "strong"):
        sim = MergeSimulation(sensor=name)
        sim.reset("heavy", SEED)
        truths, shown = [sim.snapshot], [sim.observation]
        for j in commands:
            res = sim.step(j)
            truths.append(res.snapshot)
            shown.append(res.observation)
            if res.done:
                break
        runs[name] = truths, shown, sim.metrics.as_dict()
        sim.close()
    (t0, s0, m0), (t1, s1, m1) = runs["perfect"], runs["strong"]
    assert t0 == t1 and m0 == m1
    assert s0 == t0 and s1 != t1
    assert all(a.ego == b.ego for a, b in zip(s1, t1))


def test_evaluate_records_the_sensor_and_refuses_an_unknown_one(tmp_path):
    out = tmp_path / "e.json"
    base = [sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--agent", "st", "--episodes", "1", "--seed",
            str(SEED), "--workers", "1"]
    r = subprocess.run(base + ["--sensor", "moderate", "--json", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    import json
    assert json.loads(out.read_text())["sensor"] == "moderate"
    r = subprocess.run(base + ["--sensor", "foggy"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "unknown sensor model 'foggy'" in r.stderr
