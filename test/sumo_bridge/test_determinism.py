"""Same seed + same commands => the same episode, whatever ran before in the process; different seeds differ."""
from __future__ import annotations

import numpy as np
import pytest

from gap_planner.gap_seeking import gap_seeking_jerk
from sumo_bridge.simulation import Outcome
from sumo_helpers import highway_ids, metrics_key, snapshot_key

RANDOM_JERKS = np.random.default_rng(12345).uniform(-5.0, 5.0, size=500)


def _episode(sim, traffic, seed, policy, max_ticks=500):
    """Run one episode; returns (snapshot keys, outcomes, applied jerks, metrics key)."""
    snap = sim.reset(traffic, seed)
    keys, outcomes, applied = [snapshot_key(snap)], [], []
    for k in range(max_ticks):
        res = sim.step(policy(snap, k))
        keys.append(snapshot_key(res.snapshot))
        outcomes.append(res.outcome)
        applied.append(res.applied_jerk)
        snap = res.snapshot
        if res.done:
            break
    return keys, outcomes, applied, metrics_key(sim.metrics)


def _gap_seeking(snap, k):
    return gap_seeking_jerk(snap)


def _random(snap, k):
    return RANDOM_JERKS[k]


def _full_throttle(snap, k):
    return 100.0


def _stop(snap, k):
    return -5.0


def _assert_same(a, b, what):
    keys_a, out_a, jerk_a, met_a = a
    keys_b, out_b, jerk_b, met_b = b
    assert len(keys_a) == len(keys_b), f"{what}: {len(keys_a)} vs {len(keys_b)} ticks"
    for i, (ka, kb) in enumerate(zip(keys_a, keys_b)):
        assert ka == kb, f"{what}: snapshots differ at tick {i}"
    assert out_a == out_b and jerk_a == jerk_b
    assert met_a == met_b, f"{what}: metrics differ"


def _interfere(sim, ls):
    """Other episodes in between: other models and seeds, a crash, an abandoned episode, a staged highway pile-up."""
    _episode(sim, "fast", 99, _full_throttle)
    _episode(sim, "low", 5, _random)
    _episode(sim, "moderate", 17, _stop, max_ticks=37)   # abandoned mid-episode
    sim.reset("medium", 8)
    cars = sorted(highway_ids(ls), key=lambda v: ls.vehicle.getPosition(v)[0])
    ls.vehicle.setSpeedMode(cars[3], 0)
    ls.vehicle.setSpeed(cars[3], 30.0)
    ls.vehicletype.setMinGap("hw", 3.0)   # changed SUMO state that a reset must not carry over
    for _ in range(20):
        sim.step(-5.0)


@pytest.mark.parametrize("traffic, seed, policy", [("heavy", 7, _gap_seeking), ("medium", 3, _gap_seeking),
                                                   ("heavy", 11, _random), ("fast", 2, _full_throttle)])
def test_same_seed_same_episode_after_other_episodes(sim, ls, traffic, seed, policy):
    first = _episode(sim, traffic, seed, policy)
    assert len(first[0]) > 5
    _interfere(sim, ls)
    second = _episode(sim, traffic, seed, policy)
    _assert_same(first, second, f"{traffic} seed {seed}")
    # and directly back to back
    _assert_same(first, _episode(sim, traffic, seed, policy), f"{traffic} seed {seed} (repeat)")


def test_interactive_episode_is_reproduced(sim, ls):
    """A non-trivial case for determinism: highway cars react to the ego (they brake), and still it repeats."""
    for seed in range(10):
        run = _episode(sim, "heavy", seed, _gap_seeking)
        if sim.metrics.max_highway_brake > 0.5:
            break
    else:
        pytest.fail("no episode in which the highway cars braked for the ego")
    _interfere(sim, ls)
    _assert_same(run, _episode(sim, "heavy", seed, _gap_seeking), f"heavy seed {seed}")


def _initial_traffic(sim, ls, traffic, seed):
    snap = sim.reset(traffic, seed)
    xs = tuple(sorted(round(ls.vehicle.getPosition(v)[0], 9) for v in highway_ids(ls)))
    return snap.ego.speed, xs


def test_different_seeds_give_different_traffic(sim, ls):
    worlds = [_initial_traffic(sim, ls, "heavy", seed) for seed in range(6)]
    speeds = [w[0] for w in worlds]
    assert len(set(speeds)) == len(speeds)
    for i in range(len(worlds)):
        for j in range(i + 1, len(worlds)):
            xi, xj = worlds[i][1], worlds[j][1]
            n = min(len(xi), len(xj))
            assert np.max(np.abs(np.array(xi[-n:]) - np.array(xj[-n:]))) > 1.0, f"seeds {i} and {j}: same traffic"
    # the same seed again gives the same world
    assert _initial_traffic(sim, ls, "heavy", 3) == worlds[3]
    # large and numpy seeds are accepted, and distinct large seeds give distinct traffic
    a = _initial_traffic(sim, ls, "heavy", 2**62 + 1)
    b = _initial_traffic(sim, ls, "heavy", np.int64(2**62 + 2))
    assert a != b


def test_different_seeds_give_different_outcomes(sim):
    """Across seeds the same (closed-loop) controller sees different episodes: tick counts are not all equal."""
    ticks = {len(_episode(sim, "heavy", seed, _gap_seeking)[1]) for seed in range(5)}
    assert len(ticks) > 1


@pytest.mark.parametrize("seed", [-1, 2**63, 1.5, "3", None])
def test_bad_seed_rejected(sim, seed):
    with pytest.raises(ValueError):
        sim.reset("heavy", seed)
    sim.reset("heavy", 0)
    assert sim.step(0.0).outcome == Outcome.RUNNING
