"""The traffic switch's estimate and choice (merge_world.traffic_sensing) on constructed world states, the shipped
policies behind it (ddpg_policy.switching), and the switched agents in whole episodes."""
from __future__ import annotations

import dataclasses
import json
import math
import shutil

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from merge_world.config import ConfigError
from merge_world.scenes import make_snapshot
from merge_world.traffic_sensing import (PolicySwitch, SwitchParams, TrafficEstimate, TrafficSignature,
                                         WindowMedian, choose_policy, fit_distance, predicted_s)

SHIPPED = {"heavy": TrafficSignature(7.0, 1.2, 2.0), "medium": TrafficSignature(7.0, 1.8, 2.6),
           "low": TrafficSignature(7.0, 2.4, 3.2), "moderate": TrafficSignature(11.0, 1.2, 2.0),
           "fast": TrafficSignature(15.0, 1.2, 2.0)}


DT = 0.2   # s, the bridge's tick


def platoon_state(speed: float, headway: float, n: int = 12, tick: int = 0, episode: int = 0):
    """n highway cars at ``speed``, front to front ``headway`` seconds apart, at ``tick`` of a platoon that drives on
    exactly (so consecutive ticks give track residuals of 0)."""
    t = tick * DT
    snap = make_snapshot(ego_s=100.0, cars=[(120.0 - k * speed * headway + speed * t, speed) for k in range(n)],
                         tick=tick, time=t)
    return dataclasses.replace(snap, episode_id=episode)


def estimate_of(*states) -> TrafficEstimate:
    est = TrafficEstimate()
    for s in states:
        est.observe(s)
    return est


def tracked(speed: float, headway: float, n: int = 12) -> TrafficEstimate:
    """The estimate after two exact ticks of a platoon: every car seen twice."""
    return estimate_of(platoon_state(speed, headway, n, tick=0), platoon_state(speed, headway, n, tick=1))


def test_the_estimate_is_the_median_speed_and_headway_of_what_was_seen():
    est = estimate_of(platoon_state(7.0, 1.6), platoon_state(7.0, 2.0))
    assert len(est.speeds) == 24 and len(est.headways) == 22
    assert est.speed == pytest.approx(7.0)
    assert est.headway == pytest.approx(1.8)          # the median of eleven 1.6 s and eleven 2.0 s headways
    assert math.isnan(TrafficEstimate().speed) and math.isnan(TrafficEstimate().headway)


def test_a_queue_gives_speeds_but_no_headways():
    est = estimate_of(platoon_state(0.5, 10.0))
    assert len(est.speeds) == 12 and len(est.headways) == 0


@pytest.mark.parametrize("speed, headway, chosen", [
    (7.0, 1.6, "heavy"), (7.0, 2.2, "medium"), (7.0, 2.8, "low"), (11.0, 1.6, "moderate"), (15.0, 1.6, "fast"),
    (6.5, 1.7, "heavy"),        # the heavy model's IDM drivers (6.5 m/s sensed on validation seeds)
    (3.0, 2.4, None),           # a crawling queue: slower than any policy's training by far
    (19.0, 1.55, None),         # faster than the fast model by more than its tolerance
    (7.0, 4.0, None),           # sparser than the low model by more than the tolerance
])
def test_the_nearest_fitting_policy_or_none(speed, headway, chosen):
    assert choose_policy(tracked(speed, headway), SHIPPED) == chosen


def test_a_policy_fits_only_within_both_tolerances():
    p = SwitchParams(speed_tolerance=0.2, headway_tolerance=0.3)
    heavy = SHIPPED["heavy"]
    assert fit_distance(7.0, 1.6, heavy, p) == 0.0
    assert fit_distance(8.4 - 1e-9, 1.6, heavy, p) == pytest.approx(1.0)     # +20% of 7 m/s: the edge
    assert fit_distance(8.4 + 1e-6, 1.6, heavy, p) == math.inf
    assert fit_distance(7.0, 2.3 + 1e-6, heavy, p) == math.inf                # 0.3 s beyond headway_max 2.0


def test_no_choice_before_enough_headways():
    few = tracked(7.0, 1.6, n=3)      # 2 headways a tick
    assert len(few.headways) == 4
    assert choose_policy(few, SHIPPED, SwitchParams(min_headways=10)) is None
    assert choose_policy(few, SHIPPED, SwitchParams(min_headways=4)) == "heavy"


def moving_platoon(ticks: int, jitter_sd: float = 0.0, seed: int = 0):
    """A heavy-traffic platoon (7 m/s, 1.6 s) driving on for ``ticks`` ticks, seen exactly or with its positions
    jittered (normal, ``jitter_sd`` m)."""
    import numpy as np
    rng = np.random.default_rng(seed)
    out = []
    for k in range(ticks):
        snap = platoon_state(7.0, 1.6, tick=k)
        others = tuple(dataclasses.replace(c, s=c.s + rng.normal(0.0, jitter_sd) * (jitter_sd > 0))
                       for c in snap.others)
        out.append(dataclasses.replace(snap, others=others))
    return out


def test_exact_tracks_keep_the_policy_and_jittery_ones_leave_st_alone():
    exact = estimate_of(*moving_platoon(6))
    assert len(exact.residuals) == 5 * 12 and exact.track_residual == pytest.approx(0.0, abs=1e-9)
    assert choose_policy(exact, SHIPPED) == "heavy"
    noisy = estimate_of(*moving_platoon(6, jitter_sd=0.5))     # the moderate sensor's position noise
    assert noisy.track_residual > 0.2
    assert noisy.speed == pytest.approx(7.0) and choose_policy(noisy, SHIPPED) is None   # the traffic still fits
    assert choose_policy(noisy, SHIPPED, SwitchParams(max_track_residual=5.0)) == "heavy"


def test_a_first_state_or_a_stale_one_gives_no_residual():
    first, later = moving_platoon(2)
    assert len(estimate_of(first).residuals) == 0 and math.isnan(estimate_of(first).track_residual)
    stale = dataclasses.replace(later, time=5.0)                     # seen again 5 s later: predicts nothing
    assert len(estimate_of(first, stale).residuals) == 0
    # the traffic fits heavy on either, but nothing yet says the observations are exact: no policy
    assert len(estimate_of(first).headways) >= SwitchParams().min_headways
    assert choose_policy(estimate_of(first), SHIPPED) is None
    assert choose_policy(estimate_of(first, stale), SHIPPED) is None
    assert choose_policy(estimate_of(first, later), SHIPPED) == "heavy"


def test_a_braking_car_is_predicted_to_stop_not_to_reverse():
    assert predicted_s(10.0, 2.0, -4.0, 1.0) == pytest.approx(10.5)   # stops after 0.5 s, 0.5 m on
    assert predicted_s(10.0, 2.0, 1.0, 0.2) == pytest.approx(10.42)


def test_ties_go_to_the_first_name_whatever_the_catalog_order():
    twins = {"b": TrafficSignature(7.0, 1.2, 2.0), "a": TrafficSignature(7.0, 1.2, 2.0)}
    assert choose_policy(tracked(7.0, 1.6), twins) == "a"


def test_in_one_process_the_estimate_is_the_episodes():
    switch = PolicySwitch(SHIPPED)
    assert switch.observe(platoon_state(7.0, 2.8, tick=0, episode=1)) is None   # no car seen twice yet
    assert switch.observe(platoon_state(7.0, 2.8, tick=1, episode=1)) == "low"
    n = len(switch.estimate.headways)
    assert switch.observe(platoon_state(7.0, 1.6, tick=0, episode=2)) is None     # a new episode: a new estimate
    assert switch.observe(platoon_state(7.0, 1.6, tick=1, episode=2)) == "heavy"
    assert len(switch.estimate.headways) == n


def test_a_streams_own_estimate_moves_only_its_choice():
    """A node passes each tick stream's estimate (merge_world.guard.TickSequence keeps it with the stream)."""
    switch, real, fake = PolicySwitch(SHIPPED), TrafficEstimate(), TrafficEstimate()
    for t in range(3):
        assert switch.observe(platoon_state(7.0, 1.6, tick=t, episode=1), real) == (None if t == 0 else "heavy")
        switch.observe(platoon_state(15.0, 1.6, tick=t + 1000, episode=1), fake)
    assert switch.observe(platoon_state(15.0, 1.6, tick=1003, episode=1), fake) == "fast"
    assert switch.observe(platoon_state(7.0, 1.6, tick=3, episode=1), real) == "heavy"
    assert len(real.headways) == 4 * 11 and switch.estimate is real


def test_bad_samples_are_skipped_and_unsorted_cars_are_sorted():
    snap = platoon_state(7.0, 1.6)
    cars = list(reversed(snap.others))                                  # not sorted by s
    nan_car = dataclasses.replace(cars[0], id="nan", speed=float("nan"))
    twin = dataclasses.replace(cars[1], id="twin")                      # at the same s as another car
    est = estimate_of(dataclasses.replace(snap, others=tuple(cars + [nan_car, twin])))
    assert len(est.speeds) == 13 and len(est.headways) == 11 and est.headway == pytest.approx(1.6)


def test_an_estimate_keeps_the_latest_samples_only(monkeypatch):
    from merge_world import traffic_sensing
    monkeypatch.setattr(traffic_sensing, "MAX_SAMPLES", 30)
    est = estimate_of(*[platoon_state(7.0, 1.6)] * 5, *[platoon_state(11.0, 2.8)] * 5)
    assert len(est.speeds) == 30 and len(est.headways) == 30
    assert est.speed == pytest.approx(11.0) and est.headway == pytest.approx(2.8)


@pytest.mark.parametrize("bad, named", [
    ({"speed": 7.0, "headway_min": 1.2}, "missing keys ['headway_max']"),
    ({"speed": 7.0, "headway_min": 1.2, "headway_max": 2.0, "sigma": 0.5}, "unknown keys ['sigma']"),
    ({"speed": float("nan"), "headway_min": 1.2, "headway_max": 2.0}, "speed must be a finite number > 0"),
    ({"speed": 7.0, "headway_min": 2.5, "headway_max": 2.0}, "headway_min 2.5 > headway_max 2.0"),
])
def test_a_bad_signature_is_refused_with_the_field_named(bad, named):
    with pytest.raises(ConfigError, match=named.replace("[", r"\[").replace("]", r"\]")):
        TrafficSignature.from_dict(bad)


def test_switch_params_are_validated():
    for bad in ({"speed_tolerance": 0.0}, {"speed_tolerance": 1.5}, {"headway_tolerance": -1.0},
                {"min_headways": 0}, {"max_track_residual": 0.0}):
        with pytest.raises(ConfigError):
            SwitchParams(**bad)


# ---------------------------------------------------------------------------------------------- the artefacts
def test_the_shipped_policies_record_their_training_traffic():
    from merge_offline.agents import default_model_dir
    from sumo_bridge.scenario import traffic_model
    from ddpg_policy.switching import SwitchingPolicy
    names = ("heavy", "medium", "low", "moderate", "fast")
    sp = SwitchingPolicy([default_model_dir(n) for n in names])
    assert sorted(sp.policies) == sorted(names)
    for n in names:   # the signature the switch reads is the traffic model's, as training writes it
        assert sp.switch.catalog[n].as_dict() == traffic_model(n).signature()


def test_an_artefact_without_a_signature_or_with_a_duplicate_traffic_is_refused(tmp_path):
    from ddpg_policy.artefact import ArtefactError
    from ddpg_policy.switching import SwitchingPolicy
    from merge_offline.agents import default_model_dir
    plain = tmp_path / "plain"
    shutil.copytree(default_model_dir("heavy"), plain)
    meta = json.loads((plain / "metadata.json").read_text())
    del meta["traffic_signature"]
    (plain / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(ArtefactError, match="has no traffic_signature"):
        SwitchingPolicy([plain])
    with pytest.raises(ArtefactError, match="names another switched policy's traffic"):
        SwitchingPolicy([default_model_dir("heavy"), default_model_dir("heavy")])


# ---------------------------------------------------------------------------------------------- whole episodes
@pytest.fixture(scope="module")
def sim():
    from sumo_bridge.scenario import load_traffic_models
    from sumo_bridge.simulation import MergeSimulation
    from merge_world.config import share_file
    s = MergeSimulation(traffic_models=load_traffic_models(
        extra=share_file("sumo_bridge", "config/traffic_models_unseen.yaml")))
    yield s
    s.close()


def test_in_traffic_no_policy_fits_the_switched_rl_agent_brakes_as_the_graphs_does(sim):
    """The graph's rl agent has no ST planner beside the policy: where no policy fits, its supervisor brakes."""
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    trace = []
    switched = run_episode(sim, make_agent("rl", switch=True), "crawl", 10_700_000, trace=trace)
    assert set(switched["policies"]) == {"none"}
    assert all(j <= 0.0 for _, j in trace[:10]) and min(j for _, j in trace) < 0.0


def test_in_traffic_no_policy_fits_the_switched_combined_agent_is_st_alone(sim):
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    seed = 10_700_000
    switched = run_episode(sim, make_agent("combined", switch=True), "dense_fast", seed)
    st = run_episode(sim, make_agent("st"), "dense_fast", seed)
    assert set(switched["policies"]) == {"none"} and set(switched["rules"]) == {"rl_unavailable"}
    for k in ("outcome", "ticks", "mean_abs_jerk", "time_to_merge", "min_gap"):
        assert switched[k] == st[k] or (math.isnan(switched[k]) and math.isnan(st[k])), k


@pytest.mark.parametrize("agent", ["rl", "combined"])
def test_in_a_training_traffic_the_switched_agent_drives_its_policy(sim, agent):
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    seed = 10_700_001
    switched = run_episode(sim, make_agent(agent, switch=True), "low", seed)
    # tick 0: no car seen twice, no policy; from tick 1 the exact tracks and the traffic choose low's
    assert switched["policies"] == {"low": switched["ticks"] - 1, "none": 1}
    assert switched["outcome"] == "merged"
    if agent == "combined":
        assert switched["rules"]["rl_unavailable"] == 1


@pytest.mark.parametrize("sensor", ["moderate", "strong"])
def test_under_a_noisy_sensor_the_product_drives_exactly_as_st_alone(sensor):
    """A policy is trusted only on observations as exact as its training's: from an episode's first world state
    (no car seen twice yet) and under either noisy sensor (track residuals about 0.5 m and more), no policy fits,
    so the product's episode is ST's, tick for tick."""
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    noisy = MergeSimulation(sensor=sensor)
    try:
        seed = 10_700_002
        st_trace, product_trace = [], []
        st = run_episode(noisy, make_agent("st"), "heavy", seed, trace=st_trace)
        product = run_episode(noisy, make_agent("product"), "heavy", seed, trace=product_trace)
    finally:
        noisy.close()
    assert product["policies"] == {"none": product["ticks"]}
    assert product_trace == st_trace
    assert (product["outcome"], product["ticks"]) == (st["outcome"], st["ticks"])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(st.floats(min_value=0.0, max_value=60.0), st.sampled_from([0.5, 1.0, 2.0, 0.0, -0.0]),
                          st.floats()), max_size=60),
       st.integers(min_value=1, max_value=25))
def test_the_window_median_is_numpys_median_of_the_latest_samples(samples, maxlen):
    """Bit for bit (the sign of a zero too), after every sample, with the oldest dropped past maxlen (repeated
    values, infinities and NaNs included: a NaN in the window makes the median NaN, as np.median's)."""
    w = WindowMedian(maxlen)
    assert math.isnan(w.median())
    for i, x in enumerate(samples):
        w.append(x)
        latest = samples[max(0, i + 1 - maxlen):i + 1]
        assert len(w) == len(latest) and np.array_equal(list(w), latest, equal_nan=True)
        want = float(np.median(np.array(latest)))
        got = w.median()
        assert (math.isnan(got) and math.isnan(want)) or np.float64(got).tobytes() == np.float64(want).tobytes()


def test_a_window_without_room_is_refused():
    with pytest.raises(ConfigError, match="maxlen 0"):
        WindowMedian(0)
