"""Bad input is refused with errors that name what is wrong, and the simulation stays usable afterwards."""
from __future__ import annotations

import math

import pytest

from merge_world.config import ConfigError
from sumo_bridge.scenario import TrafficModel, load_scenario, load_traffic_models, traffic_model
from sumo_bridge.simulation import Outcome
from sumo_helpers import metrics_key, snapshot_key

GOOD_MODEL = """\
heavy:
  headway_min: 1.2
  headway_max: 2.0
  speed: 7.0
  driver: {tau: 0.4, min_gap: 0.5}
"""


def _write(tmp_path, text, name="models.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_models_are_the_papers():
    models = load_traffic_models()
    expected = {"heavy": (1.2, 2.0, 7.0), "medium": (1.8, 2.6, 7.0), "low": (2.4, 3.2, 7.0),
                "moderate": (1.2, 2.0, 11.0), "fast": (1.2, 2.0, 15.0)}
    for name, (lo, hi, v) in expected.items():
        m = models[name]
        assert (m.name, m.headway_min, m.headway_max, m.speed, m.driver.length) == (name, lo, hi, v, 5.0)


def test_good_temp_file_loads(tmp_path):
    models = load_traffic_models(_write(tmp_path, GOOD_MODEL))
    assert set(models) == {"heavy"} and models["heavy"].driver.tau == 0.4


def test_unknown_traffic_model_named(sim):
    with pytest.raises(ConfigError, match="rush_hour"):
        sim.reset("rush_hour", 1)
    with pytest.raises(ConfigError, match="rush_hour"):
        traffic_model("rush_hour")
    sim.reset("heavy", 1)
    assert sim.step(0.0).outcome == Outcome.RUNNING


def test_invalid_yaml(tmp_path):
    p = _write(tmp_path, "heavy:\n  headway_min: [1.2\n  speed: 7\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_traffic_models(p)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_traffic_models(tmp_path / "nope.yaml")


@pytest.mark.parametrize("text", ["", "- a\n- b\n", "just a string\n"])
def test_not_a_mapping(tmp_path, text):
    with pytest.raises(ConfigError):
        load_traffic_models(_write(tmp_path, text))


def test_unknown_key_named(tmp_path):
    p = _write(tmp_path, GOOD_MODEL + "  headway_mean: 1.6\n")
    with pytest.raises(ConfigError, match=r"traffic_models\.heavy.*headway_mean"):
        load_traffic_models(p)


def test_unknown_driver_key_named(tmp_path):
    p = _write(tmp_path, GOOD_MODEL.replace("min_gap: 0.5", "min_gap: 0.5, reaction_time: 1.0"))
    with pytest.raises(ConfigError, match=r"traffic_models\.heavy\.driver.*reaction_time"):
        load_traffic_models(p)


@pytest.mark.parametrize("line, key", [("  speed: fast\n", "speed"), ("  speed: .nan\n", "speed"),
                                       ("  headway_min: true\n", "headway_min")])
def test_wrong_type_named(tmp_path, line, key):
    text = "".join(line if ln.split(":")[0] == line.split(":")[0] else ln
                   for ln in GOOD_MODEL.splitlines(keepends=True))
    with pytest.raises(ConfigError, match=rf"traffic_models\.heavy\.{key}"):
        load_traffic_models(_write(tmp_path, text))


@pytest.mark.parametrize("body, what", [("headway_min: 2.0, headway_max: 1.2, speed: 7.0", "headway_max"),
                                        ("headway_min: 1.2, headway_max: 1e308, speed: 7.0", "headway_max <= 600"),
                                        ("headway_min: 0.5, headway_max: 1.0, speed: 7.0", "overlap"),
                                        ("headway_min: 1.2, headway_max: 2.0, speed: 45.0", "speed"),
                                        ("headway_min: 1.2, headway_max: 2.0, speed: 7.0, driver: {tau: 0}", "tau")])
def test_out_of_range_refused(tmp_path, body, what):
    """Range checks name the traffic model and the quantity."""
    with pytest.raises(ConfigError, match=rf"traffic_models\.jam.*{what}"):
        load_traffic_models(_write(tmp_path, "jam: {" + body + "}\n"))


def test_missing_required_key(tmp_path):
    with pytest.raises(ConfigError, match=r"traffic_models\.heavy"):
        load_traffic_models(_write(tmp_path, "heavy: {headway_min: 1.2, speed: 7.0}\n"))


def test_scenario_range_error_located(tmp_path):
    p = _write(tmp_path, "ego: {jerk_min: 1.0}\n", "scenario.yaml")
    with pytest.raises(ConfigError, match=r"^scenario.*jerk_min"):
        load_scenario(p)


def test_unknown_scenario_key_named(tmp_path):
    p = _write(tmp_path, "tick: 0.2\nego:\n  jerk_maxx: 5.0\n", "scenario.yaml")
    with pytest.raises(ConfigError, match=r"scenario\.ego.*jerk_maxx"):
        load_scenario(p)


def test_custom_model_object_runs(sim):
    """A TrafficModel built in code is accepted by reset (traffic models are data)."""
    m = TrafficModel("sparse", headway_min=4.0, headway_max=5.0, speed=10.0)
    snap = sim.reset(m, 3)
    assert sim.metrics.traffic_model == "sparse"
    assert all(c.speed == 10.0 for c in snap.others)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_jerk_rejected_and_simulation_still_usable(sim, bad):
    def run(insert_bad_at):
        snap = sim.reset("heavy", 9)
        keys = [snapshot_key(snap)]
        for k in range(30):
            if k == insert_bad_at:
                with pytest.raises(ValueError):
                    sim.step(bad)
                assert sim.snapshot.tick == k and sim.metrics.ticks == k   # nothing advanced
            res = sim.step(1.0 if k < 10 else -2.0)
            keys.append(snapshot_key(res.snapshot))
        return keys, metrics_key(sim.metrics)

    clean_keys, clean_metrics = run(None)
    bad_keys, bad_metrics = run(12)
    assert bad_keys == clean_keys   # the rejected command changed nothing
    assert bad_metrics == clean_metrics


def test_step_before_reset_refused():
    from sumo_bridge.simulation import MergeSimulation
    fresh = MergeSimulation()
    with pytest.raises(RuntimeError):
        fresh.step(0.0)
