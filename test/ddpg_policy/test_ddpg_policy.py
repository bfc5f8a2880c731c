"""DDPG half: observation, reward, training config, artefact round trip and its errors, policy speed, evaluation.

Fast (well under a minute): the SB3 models are trained for a few hundred steps only.
"""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from merge_world.config import ConfigError
from merge_world.observation import PAPER_SPEC, ObservationSpec, build_observation
from sumo_bridge.reward import RewardWeights, reward
from sumo_bridge.simulation import Outcome
from merge_world.world import VehicleState, WorldSnapshot

from ddpg_policy.artefact import (ACTOR_FILE, META_FILE, ArtefactError, export_artefact, load_policy, sha256_file,
                                  write_artefact)
from merge_offline.evaluate_rl import eval_seeds, run_episodes, summarize
from ddpg_policy.policy import JerkActor, TorchPolicy
from merge_offline.train_config import CosineSchedule, TrainConfig, load_train_config

ROOT = Path(__file__).resolve().parents[2]
torch.set_num_threads(1)


# ---------------------------------------------------------------------------------------------------- observation
def car(vid, x, y=0.0, speed=7.0, accel=0.0):
    return VehicleState(vid, x, y, s=x + 200.0, speed=speed, accel=accel)


def snapshot(ego, others, sensor_range=125.0):
    return WorldSnapshot(time=0.0, tick=0, episode_id=1, merge_s=150.0, goal_s=250.0, ego=ego,
                         others=tuple(others), sensor_range=sensor_range)


EGO = VehicleState("ego", -50.0, -10.0, s=100.0, speed=10.0, accel=1.0)


def test_observation_two_closest_each_side_scaled():
    others = [car("a3", 0.0, speed=9.0), car("b2", -70.0, speed=6.0, accel=-0.5), car("a1", -40.0, speed=8.0, accel=1.5),
              car("b3", -100.0), car("a2", -20.0, speed=7.0, accel=-2.0), car("b1", -55.0, speed=12.0, accel=0.3)]
    obs = build_observation(snapshot(EGO, others))
    assert obs.shape == (20,) and obs.dtype == np.float32
    expected = [-50 / 300, -10 / 100, 10 / 30, 1 / 9,
                10 / 125, (8 - 10) / 30, 1.5 / 9, 1,       # a1: closest ahead
                30 / 125, (7 - 10) / 30, -2 / 9, 1,        # a2
                -5 / 125, (12 - 10) / 30, 0.3 / 9, 1,      # b1: closest behind
                -20 / 125, (6 - 10) / 30, -0.5 / 9, 1]     # b2  (a3 and b3 are third closest: left out)
    np.testing.assert_allclose(obs, expected, rtol=1e-6, atol=1e-7)


def test_observation_absent_cars_are_zero():
    obs = build_observation(snapshot(EGO, [car("a1", -30.0, speed=10.0)]))
    np.testing.assert_allclose(obs[4:8], [20 / 125, 0.0, 0.0, 1.0], atol=1e-7)
    assert not obs[8:].any()
    empty = build_observation(snapshot(EGO, []))
    assert not empty[4:].any() and empty[2] == pytest.approx(10 / 30)


def test_observation_sensor_range_is_euclidean_and_dx_zero_is_behind():
    others = [car("far_diag", 70.0, y=30.0),      # dx 120, dy 40: 126.5 m > 125 -> out of range
              car("edge", 74.0, y=-10.0),         # dx 124, dy 0: in range
              car("far_back", -176.0, y=-10.0),   # dx -126: out of range
              car("level", -50.0, y=0.0)]         # dx 0: behind (ahead needs a larger x)
    obs = build_observation(snapshot(EGO, others))
    np.testing.assert_allclose(obs[4:8], [124 / 125, (7 - 10) / 30, 0, 1], rtol=1e-6)
    assert not obs[8:12].any()
    np.testing.assert_allclose(obs[12:16], [0, (7 - 10) / 30, 0, 1], atol=1e-7)
    assert not obs[16:].any()
    # the range comes from the snapshot: a 100 m sensor drops the car 124 m ahead
    assert not build_observation(snapshot(EGO, others, sensor_range=100.0))[4:8].any()


def test_observation_custom_spec_slots():
    spec = ObservationSpec(name="one-each", size=12, cars_ahead=1, cars_behind=1)
    obs = build_observation(snapshot(EGO, [car("a1", -40.0), car("a2", -20.0), car("b1", -60.0)]), spec)
    assert obs.shape == (12,)
    assert obs[4] == pytest.approx(10 / 125) and obs[8] == pytest.approx(-10 / 125)


# ---------------------------------------------------------------------------------------------------- reward
def test_reward_terms():
    assert reward(Outcome.MERGED, 0.0) == pytest.approx(10 - 0.02)
    assert reward(Outcome.CRASHED, 1.0) == pytest.approx(-10 - 0.02 - 0.02)
    assert reward(Outcome.RUNNING, 3.0) == pytest.approx(-0.02 - 0.02 * 9)
    assert reward(Outcome.TIMED_OUT, -2.0) == pytest.approx(-0.02 - 0.02 * 4)
    w = RewardWeights(success=1.0, per_step=0.5, jerk=0.1)
    assert reward(Outcome.MERGED, 2.0, w) == pytest.approx(1 - 0.5 - 0.4)


def test_the_courtesy_term_charges_the_imposed_deceleration_beyond_the_comfortable_level_up_to_the_limit():
    paper = RewardWeights()
    assert reward(Outcome.RUNNING, 1.0, paper, imposed=9.0) == reward(Outcome.RUNNING, 1.0, paper)   # off
    w = RewardWeights(courtesy=2.0)
    base = reward(Outcome.RUNNING, 1.0, w)
    assert reward(Outcome.RUNNING, 1.0, w, imposed=2.9) == base
    assert reward(Outcome.RUNNING, 1.0, w, imposed=4.0) == pytest.approx(base - 2.0)
    assert reward(Outcome.RUNNING, 1.0, w, imposed=float("inf")) == pytest.approx(base - 2.0 * 9.0)   # read up to 6


def test_env_reward_uses_clipped_jerk():
    import gymnasium as gym
    import sumo_bridge.gym_env  # noqa: F401
    env = gym.make("MergeStack/OnRampMerge-v0", traffic="low")
    env.reset(seed=3)
    _, r, term, trunc, info = env.step(np.array([7.0], dtype=np.float32))   # clipped to the 5 m/s^3 limit
    assert not (term or trunc)
    assert r == pytest.approx(-0.02 - 0.02 * 25)
    env.close()


def test_training_env_gets_the_configured_reward_weights():
    from merge_offline.training import make_env
    cfg = load_train_config(overrides={"reward_per_step": 0.1, "reward_jerk": 0.05, "traffic": "low"})
    env = make_env(cfg)
    assert env.unwrapped.weights == RewardWeights(success=10.0, per_step=0.1, jerk=0.05)
    env.reset(seed=3)
    _, r, *_ = env.step(np.array([2.0], dtype=np.float32))
    assert r == pytest.approx(-0.1 - 0.05 * 4.0)
    env.close()
    with pytest.raises(ConfigError, match="reward weights"):
        load_train_config(overrides={"reward_jerk": -0.01})


# ---------------------------------------------------------------------------------------------------- config
def test_default_yaml_matches_dataclass_defaults():
    cfg = load_train_config()
    assert cfg == TrainConfig()
    assert (cfg.algorithm, cfg.discount, cfg.learning_rate, cfg.batch_size, cfg.polyak_tau, cfg.replay_size,
            cfg.learning_starts, cfg.hidden_sizes) == ("ddpg", 0.98, 2e-4, 100, 0.005, 1_000_000, 5000, (400, 300))
    assert cfg.reward_weights() == RewardWeights(10.0, 0.02, 0.02)   # the paper's w1, w2, w3
    assert cfg.scaled_noise_sigma(-5.0, 5.0) == pytest.approx(0.1)


def test_config_rejects_unknown_and_bad_keys(tmp_path):
    with pytest.raises(ConfigError, match="learning_rat"):
        load_train_config(overrides={"learning_rat": 1e-3})
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump({"traffic": "medium", "batchsize": 64}))
    with pytest.raises(ConfigError, match="batchsize"):
        load_train_config(p)
    with pytest.raises(ConfigError, match="algorithm"):
        load_train_config(overrides={"algorithm": "ppo"})
    with pytest.raises(ConfigError, match="total_steps"):
        load_train_config(overrides={"total_steps": "many"})
    assert load_train_config(overrides={"hidden_sizes": [64, 64], "seed": 2}).hidden_sizes == (64, 64)


def test_cosine_schedule_and_cli_overrides():
    s = CosineSchedule(2e-4)
    assert s(1.0) == pytest.approx(2e-4) and s(0.5) == pytest.approx(1e-4) and s(0.0) == pytest.approx(0.0)
    import argparse
    from merge_offline.train_config import add_override_arguments, overrides_from_args
    ap = argparse.ArgumentParser()
    add_override_arguments(ap)
    ov = overrides_from_args(ap.parse_args(["--total_steps", "1000", "--traffic", "fast", "--hidden_sizes",
                                            "[32, 16]", "--save_replay_buffer", "true"]))
    assert ov == {"total_steps": 1000, "traffic": "fast", "hidden_sizes": [32, 16], "save_replay_buffer": True}
    cfg = load_train_config(overrides=ov)
    assert cfg.run_name() == "fast-ddpg-s0" and cfg.resolved_output_dir(Path("/r")) == Path("/r/runs/train/fast-ddpg-s0")


def test_exponent_floats_without_a_dot_are_numbers(tmp_path):
    """PyYAML (YAML 1.1) reads 2e-5 as a string; the CLI and the config files must read it as the number."""
    import argparse
    from merge_offline.train_config import add_override_arguments, overrides_from_args
    ap = argparse.ArgumentParser()
    add_override_arguments(ap)
    assert load_train_config(overrides=overrides_from_args(ap.parse_args(["--learning_rate", "2e-5"]))).learning_rate \
        == 2e-5
    p = tmp_path / "c.yaml"
    p.write_text("learning_rate: 1E-3\npolyak_tau: 5e-3\ntraffic: 1e5\n")  # a str field keeps its text
    with pytest.raises(ConfigError, match="traffic"):
        load_train_config(p)
    p.write_text("learning_rate: 1E-3\npolyak_tau: 5e-3\n")
    cfg = load_train_config(p)
    assert (cfg.learning_rate, cfg.polyak_tau) == (1e-3, 5e-3)


# ---------------------------------------------------------------------------------------------------- artefact
def short_config(algorithm: str) -> TrainConfig:
    return TrainConfig(algorithm=algorithm, traffic="heavy", total_steps=300, learning_starts=100, replay_size=1000,
                       batch_size=32, seed=1)


@pytest.fixture(scope="module", params=["ddpg", pytest.param("sac", marks=pytest.mark.slow)])
def trained(request, tmp_path_factory):
    """A few hundred steps of SB3 training, exported; plus real observations from the env."""
    from merge_offline.training import build_model, make_env
    cfg = short_config(request.param)
    env = make_env(cfg)
    model = build_model(cfg, env)
    model.learn(cfg.total_steps)
    folder = tmp_path_factory.mktemp(f"artefact-{cfg.algorithm}") / "artefact"
    export_artefact(model, folder, meta={"algorithm": cfg.algorithm, "traffic_model": cfg.traffic,
                                         "seed": cfg.seed, "train_config": cfg.as_dict()})
    obs, _ = env.reset(seed=12345)
    real = [obs]
    for j in (2.0, -3.0, 5.0, -5.0, 1.0, 0.5):
        obs, *_ = env.step(np.array([j], dtype=np.float32))
        real.append(obs)
    rng = np.random.default_rng(0)
    observations = np.concatenate([np.array(real), rng.normal(0, 1, (20, 20)).astype(np.float32)])
    env.close()
    return model, folder, observations


def test_artefact_round_trip_matches_sb3(trained):
    model, folder, observations = trained
    policy = load_policy(folder)
    sb3_actions = model.predict(observations, deterministic=True)[0][:, 0]
    np.testing.assert_allclose(policy.act_batch(observations), sb3_actions, atol=1e-5, rtol=0)
    np.testing.assert_allclose([policy.act(o) for o in observations], sb3_actions, atol=1e-5, rtol=0)
    np.testing.assert_allclose(policy.act_torch(observations), sb3_actions, atol=1e-5, rtol=0)
    meta = policy.metadata
    assert meta["observation_spec"] == PAPER_SPEC.as_dict()
    assert (meta["action"]["low"], meta["action"]["high"]) == (-5.0, 5.0)
    assert meta["traffic_model"] == "heavy" and meta["seed"] == 1 and meta["steps_trained"] == 300
    assert meta["train_config"]["algorithm"] == meta["algorithm"]
    assert meta["actor_sha256"] == sha256_file(folder / ACTOR_FILE) and meta["code_revision"]


def test_artefact_loads_with_torch_alone(trained, tmp_path):
    model, folder, observations = trained
    np.save(tmp_path / "obs.npy", observations)
    code = ("import json, sys, numpy as np\n"
            "from ddpg_policy.artefact import load_policy\n"
            f"p = load_policy({str(folder)!r})\n"
            f"a = [p.act(o) for o in np.load({str(tmp_path / 'obs.npy')!r})]\n"
            "assert 'stable_baselines3' not in sys.modules, 'loading imported SB3'\n"
            "print(json.dumps(a))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    np.testing.assert_allclose(json.loads(out.stdout), model.predict(observations, deterministic=True)[0][:, 0],
                               atol=1e-5, rtol=0)


@pytest.fixture
def artefact_copy(trained, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(trained[1], dst)
    return dst


def _edit_metadata(folder: Path, fn) -> None:
    meta = json.loads((folder / META_FILE).read_text())
    fn(meta)
    (folder / META_FILE).write_text(json.dumps(meta))


def test_missing_folder_and_files(artefact_copy, tmp_path):
    with pytest.raises(ArtefactError, match="folder not found"):
        load_policy(tmp_path / "nowhere")
    (artefact_copy / ACTOR_FILE).unlink()
    with pytest.raises(ArtefactError, match="missing actor.pt"):
        load_policy(artefact_copy)
    (artefact_copy / META_FILE).unlink()
    with pytest.raises(ArtefactError, match="missing metadata.json"):
        load_policy(artefact_copy)


def test_corrupted_actor_is_a_hash_mismatch(artefact_copy):
    data = bytearray((artefact_copy / ACTOR_FILE).read_bytes())
    data[len(data) // 2] ^= 0xFF
    (artefact_copy / ACTOR_FILE).write_bytes(bytes(data))
    with pytest.raises(ArtefactError, match="sha256 mismatch"):
        load_policy(artefact_copy)


def test_observation_spec_mismatch_names_the_field(artefact_copy):
    with pytest.raises(ArtefactError, match="'dx_scale'.*100.0"):
        load_policy(artefact_copy, expected_spec=ObservationSpec(dx_scale=100.0))
    _edit_metadata(artefact_copy, lambda m: m["observation_spec"].update(speed_scale=25.0))
    with pytest.raises(ArtefactError, match="'speed_scale'.*25.0.*30.0"):
        load_policy(artefact_copy)
    assert load_policy(artefact_copy, expected_spec=None).spec.speed_scale == 25.0


def test_wrong_shapes_are_reported(artefact_copy):
    state = torch.load(artefact_copy / ACTOR_FILE, weights_only=True)
    state["layers.1.weight"] = torch.zeros(300, 399)
    torch.save(state, artefact_copy / ACTOR_FILE)
    _edit_metadata(artefact_copy, lambda m: m.update(actor_sha256=sha256_file(artefact_copy / ACTOR_FILE)))
    with pytest.raises(ArtefactError, match=r"layers.1.weight has shape \(300, 399\), expected \(300, 400\)"):
        load_policy(artefact_copy)
    _edit_metadata(artefact_copy, lambda m: m["network"].update(hidden_sizes=[400, 300, 10]))
    with pytest.raises(ArtefactError, match="keys do not match"):
        load_policy(artefact_copy)


def test_bad_metadata(artefact_copy):
    (artefact_copy / META_FILE).write_text("{not json")
    with pytest.raises(ArtefactError, match="not valid JSON"):
        load_policy(artefact_copy)


# ---------------------------------------------------------------------------------------------------- policy
def test_numpy_path_equals_torch_and_is_fast(tmp_path):
    torch.manual_seed(0)
    actor = JerkActor(20, (400, 300), -5.0, 5.0)
    with torch.no_grad():
        actor.layers[-1].weight.mul_(20.0)   # push the tanh towards saturation too
    write_artefact(actor, tmp_path / "a", {"traffic_model": "heavy"})
    policy = load_policy(tmp_path / "a")
    obs = np.random.default_rng(1).normal(0, 1, (200, 20)).astype(np.float32)
    np.testing.assert_allclose(policy.act_batch(obs), policy.act_torch(obs), atol=1e-5, rtol=0)
    assert np.all(np.abs(policy.act_batch(obs)) <= 5.0)
    x = obs[0]
    for _ in range(200):
        policy.act(x)
    times = []
    for _ in range(2000):
        t = time.perf_counter()
        policy.act(x)
        times.append(time.perf_counter() - t)
    assert np.median(times) < 0.2e-3, f"act takes {np.median(times) * 1e6:.0f} us"
    with pytest.raises(ValueError, match="shape"):
        policy.act(np.zeros(19, np.float32))
    bad = x.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        policy.act(bad)


# ---------------------------------------------------------------------------------------------------- evaluation
def test_run_episodes_matches_the_gym_env(tmp_path):
    import gymnasium as gym
    import sumo_bridge.gym_env  # noqa: F401
    torch.manual_seed(3)
    actor = JerkActor()
    policy = TorchPolicy(actor)
    seeds = eval_seeds(2)
    rows = run_episodes(policy, "medium", seeds)
    assert [r["seed"] for r in rows] == seeds
    assert {"outcome", "time_to_merge", "mean_abs_jerk", "return", "ticks"} <= set(rows[0])
    env = gym.make("MergeStack/OnRampMerge-v0", traffic="medium")
    for row, seed in zip(rows, seeds):
        obs, _ = env.reset(seed=seed)
        ret, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(np.array([policy.act(obs)], np.float32))
            ret += r
            done = term or trunc
        assert info["metrics"]["outcome"] == row["outcome"] and info["metrics"]["ticks"] == row["ticks"]
        assert ret == pytest.approx(row["return"], abs=1e-6)
    env.close()
    s = summarize(rows)
    assert s["episodes"] == 2 and math.isclose(s["merge_rate"] + s["crash_rate"] + s["timeout_rate"], 1.0)


def test_train_script_end_to_end(tmp_path):
    """merge_offline.train_cli (scripts/train.py) with tiny budgets: in-process periodic evaluation, checkpoints,
    resume, export, plot."""
    from merge_offline import train_cli as train
    out = tmp_path / "run"
    common = ["--learning_starts", "100", "--replay_size", "2000", "--batch_size", "32", "--eval_every", "150",
              "--eval_episodes", "2", "--final_eval_episodes", "3", "--checkpoint_every", "200",
              "--traffic", "medium"]
    assert train.main(["--total_steps", "400", "--output_dir", str(out), *common]) == 0
    for name in ("config.yaml", "train_episodes.csv", "eval.csv", "final_eval.json", "learning_curve.png",
                 "run_summary.json", "checkpoints/model_200.zip", "checkpoints/model_400.zip"):
        assert (out / name).exists(), name
    eval_rows = (out / "eval.csv").read_text().splitlines()
    assert eval_rows[0].startswith("step,episodes,merge_rate,crash_rate") and len(eval_rows) >= 2
    policy = load_policy(out / "artefact")
    assert policy.metadata["steps_trained"] == 400 and policy.metadata["traffic_model"] == "medium"
    assert train.main(["--resume", str(out), "--total_steps", "500"]) == 0
    assert json.loads((out / "run_summary.json").read_text())["steps"] == 500
    assert load_policy(out / "artefact").metadata["steps_trained"] == 500
    assert yaml.safe_load((out / "config.yaml").read_text())["total_steps"] == 500
