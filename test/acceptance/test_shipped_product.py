"""Acceptance tests of the shipped product: the headline properties the README states, on validation seeds, at the
size each suite affords. A regression in the planner or the supervisor, or a broken shipped model, turns them red.

Quick (CI), per traffic model, EPISODES_QUICK episodes: the product (scripts/run.sh's agent: Algorithm 1 with the
liveness rule over the traffic-sensing switch, which chooses the traffic's own shipped policy) and ST alone merge in
every one, without a crash; the shipped policy loads (its actor's sha256 checked against its metadata) and, alone,
merges in every one.
--full, per traffic model, EPISODES_FULL episodes: the product, the paper's combined agent (Algorithm 1 over the
traffic's own policy) and ST never crash or time out; the policy alone
meets its target (failure rate <= 1%) unless the data show otherwise: the test fails when the 95% Wilson interval
of its failure rate lies above 1%, so a policy within the target fails it about never and a broken one always."""
from __future__ import annotations

import pytest

from merge_offline.agents import make_agent
from merge_world.seeds import VALIDATION
from merge_world.statistics import wilson_interval
from sumo_bridge.episodes import run_episode
from sumo_bridge.simulation import MergeSimulation

MODELS = ("heavy", "medium", "low", "moderate", "fast")   # every shipped policy, each on the traffic it was trained on
EPISODES_QUICK, EPISODES_FULL = 10, 300
RL_FAILURE_TARGET = 0.01


@pytest.fixture(scope="module")
def sim():
    s = MergeSimulation()
    yield s
    s.close()


def outcomes(sim, agent_name: str, model: str, episodes: int) -> list[str]:
    agent = make_agent(agent_name, trained_on=model)   # the product ignores trained_on: its switch chooses
    return [run_episode(sim, agent, model, seed)["outcome"] for seed in range(VALIDATION.start, VALIDATION.start + episodes)]


def sizes(quick: int, full: int):
    return [pytest.param(quick, id=f"{quick}_episodes"), pytest.param(full, id=f"{full}_episodes",
                                                                      marks=pytest.mark.slow)]


@pytest.mark.parametrize("episodes", sizes(EPISODES_QUICK, EPISODES_FULL))
@pytest.mark.parametrize("agent_name", ["product", "st", pytest.param("combined", marks=pytest.mark.slow)])
@pytest.mark.parametrize("model", MODELS)
def test_the_product_and_st_merge_every_episode(sim, model, agent_name, episodes):
    got = outcomes(sim, agent_name, model, episodes)
    assert got.count("merged") == episodes, {o: got.count(o) for o in set(got)}


def test_every_shipped_policy_loads_with_its_hash_and_merges_alone(sim):
    for model in MODELS:
        got = outcomes(sim, "rl", model, EPISODES_QUICK)
        assert got.count("merged") == EPISODES_QUICK, (model, {o: got.count(o) for o in set(got)})


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_the_policy_alone_meets_its_failure_target(sim, model):
    got = outcomes(sim, "rl", model, EPISODES_FULL)
    failed = EPISODES_FULL - got.count("merged")
    lo, hi = wilson_interval(failed, EPISODES_FULL)
    assert lo <= RL_FAILURE_TARGET, f"{model}: {failed} of {EPISODES_FULL} failed, 95% interval [{lo:.4f}, {hi:.4f}]"
