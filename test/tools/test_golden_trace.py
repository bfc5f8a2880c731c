"""The recorded golden trace (test/data/golden_trace.json): the shipped ST and combined agents, paper-exact and with
the courtesy extension, compute bit for bit what they computed when it was recorded, on every tick of 40 episodes.
A speed change that moves one plan by one ulp fails here; a deliberate change re-records the trace
(merge_golden_trace --write) and says so in its commit."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from merge_offline import golden

TRACE = Path(__file__).resolve().parents[1] / "data" / "golden_trace.json"


@pytest.fixture(scope="module")
def expected():
    return json.loads(TRACE.read_text())


def recorded_now(expected: dict, seeds: list[int]) -> tuple[dict, dict]:
    """The recorded episodes of ``seeds`` and the same episodes computed now."""
    eps = [e for e in expected["episodes"] if e["seed"] in seeds]
    actual = golden.record(sorted({e["agent"] for e in eps}, key=golden.AGENTS.index),
                           list(dict.fromkeys(e["traffic"] for e in eps)), seeds)
    return {**expected, "episodes": eps}, actual


def test_the_trace_covers_every_agent_and_traffic_model(expected):
    eps = expected["episodes"]
    assert {e["agent"] for e in eps} == set(golden.AGENTS)
    assert {e["traffic"] for e in eps} == set(golden.TRAFFIC)
    assert sum(len(e["ticks"]) for e in eps) > 3000
    assert all(e["result"]["outcome"] == "merged" for e in eps)


@pytest.mark.parametrize("which", ["first seed", pytest.param("second seed", marks=pytest.mark.slow)])
def test_every_tick_is_bit_identical_to_the_recorded_trace(expected, which):
    """Every agent and traffic model on one seed in the quick suite (20 episodes), on the other under --full."""
    seeds = list(dict.fromkeys(e["seed"] for e in expected["episodes"]))
    assert len(seeds) == 2
    want, got = recorded_now(expected, seeds[:1] if which == "first seed" else seeds[1:])
    assert len(want["episodes"]) == 20
    assert golden.differences(want, got) == []


def test_a_difference_is_named_with_its_episode_and_tick(expected):
    changed = copy.deepcopy(expected)
    e = changed["episodes"][3]
    e["ticks"][17][1] = "0" * 16
    changed["episodes"][5]["result"]["time_to_merge"] = "0x0p+0"
    diff = golden.differences(expected, changed)
    assert diff[0] == "{} {} seed {}: tick 17 differs (plans / policy outputs: {} -> {})".format(
        e["agent"], e["traffic"], e["seed"], expected["episodes"][3]["ticks"][17], e["ticks"][17])
    assert diff[1].endswith("the result differs in time_to_merge")
