"""The gymnasium environment: registration, gymnasium's checker, seeding, observation and the paper's reward."""
from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from gap_planner.gap_seeking import gap_seeking_jerk
from sumo_bridge.gym_env import ENV_ID, MergeEnv
from sumo_bridge.simulation import MergeSimulation

W1, W2, W3 = 10.0, 0.02, 0.02  # paper, Section VI


@pytest.fixture(scope="module")
def env():
    e = gym.make(ENV_ID)
    yield e
    e.close()


def _run(env, seed, policy, traffic=None):
    obs, info = env.reset(seed=seed, options={"traffic": traffic} if traffic else None)
    trace = [obs]
    rewards, actions = [], []
    while True:
        a = np.array([policy(env.unwrapped)], dtype=np.float32)
        obs, r, term, trunc, info = env.step(a)
        trace.append(obs)
        rewards.append(r)
        actions.append(float(np.clip(a[0], -5.0, 5.0)))
        if term or trunc:
            return trace, rewards, actions, term, trunc, info


def test_registered(env):
    assert ENV_ID in gym.registry
    assert isinstance(env.unwrapped, MergeEnv)
    assert env.action_space.shape == (1,) and env.action_space.low[0] == -5.0 and env.action_space.high[0] == 5.0
    assert env.observation_space.shape == (20,)


def test_gymnasium_env_checker_passes(env):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's advice on unbounded / non-normalised Boxes is not a failure
        check_env(env.unwrapped, skip_render_check=True)


def test_reset_seed_reproducible(env):
    o1, i1 = env.reset(seed=5)
    a = [env.step(np.array([j], dtype=np.float32)) for j in (2.0, -1.0, 4.0, 0.0, -3.0)]
    o2, i2 = env.reset(seed=5)
    b = [env.step(np.array([j], dtype=np.float32)) for j in (2.0, -1.0, 4.0, 0.0, -3.0)]
    np.testing.assert_array_equal(o1, o2)
    assert i1 == i2 and i1["episode_seed"] == 5
    for sa, sb in zip(a, b):
        np.testing.assert_array_equal(sa[0], sb[0])
        assert sa[1:4] == sb[1:4]
    o3, _ = env.reset(seed=6)
    assert not np.array_equal(o1, o3)


def test_unseeded_resets_follow_the_seeded_generator(env):
    env.reset(seed=3)
    seq1 = [env.reset()[1]["episode_seed"] for _ in range(3)]
    env.reset(seed=3)
    seq2 = [env.reset()[1]["episode_seed"] for _ in range(3)]
    assert seq1 == seq2 and len(set(seq1)) == 3


def test_observation_matches_snapshot(env):
    obs, info = env.reset(seed=2, options={"traffic": "low"})
    assert info["traffic"] == "low" and env.unwrapped.sim.metrics.traffic_model == "low"
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    e = env.unwrapped.sim.snapshot.ego
    np.testing.assert_allclose(obs[:4], [e.x / 300.0, e.y / 100.0, e.speed / 30.0, 0.0], rtol=1e-6)
    present = obs[4:].reshape(4, 4)[:, 3]
    assert set(present.tolist()) <= {0.0, 1.0}


def test_reward_on_merge(env):
    for seed in range(8):
        trace, rewards, actions, term, trunc, info = _run(env, seed, lambda u: gap_seeking_jerk(u.sim.snapshot),
                                                          traffic="low")
        if info["outcome"] == "merged":
            break
    else:
        pytest.fail("the gap-seeking controller merged in none of 8 low-traffic episodes")
    assert term and not trunc
    assert rewards[-1] == pytest.approx(W1 - W2 - W3 * actions[-1] ** 2)
    np.testing.assert_allclose(rewards[:-1], [-W2 - W3 * a * a for a in actions[:-1]], rtol=1e-9)
    assert info["metrics"]["outcome"] == "merged" and info["metrics"]["ticks"] == len(rewards)


def test_reward_on_crash_and_action_clipping(env):
    trace, rewards, actions, term, trunc, info = _run(env, 0, lambda u: 100.0, traffic="heavy")
    assert info["outcome"] == "crashed" and term and not trunc
    assert rewards[-1] == pytest.approx(-W1 - W2 - W3 * 25.0)   # the action is clipped to 5 before the penalty
    np.testing.assert_allclose(rewards[:-1], -W2 - W3 * 25.0)
    assert all(np.isfinite(o).all() for o in trace)


def test_timeout_is_truncation(env):
    trace, rewards, actions, term, trunc, info = _run(env, 4, lambda u: -5.0)
    assert trunc and not term and info["outcome"] == "timed_out" and len(rewards) == 500
    with pytest.raises(RuntimeError):
        env.step(np.array([0.0], dtype=np.float32))


def test_newer_simulation_takes_over(env):
    """libsumo holds one simulation per process: a newer MergeSimulation takes it, the older refuses to step."""
    env.reset(seed=1)
    other = MergeSimulation()
    other.reset("heavy", 1)
    with pytest.raises(RuntimeError, match="took over"):
        env.step(np.array([0.0], dtype=np.float32))
    other.close()
    obs, _ = env.reset(seed=1)   # the env takes it back
    env.step(np.array([0.0], dtype=np.float32))
