"""The full graph (bridge, ST planner, DDPG policy, supervisor as processes) and the in-process combined agent give
the same commands and outcomes for the same seeds."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
import torch

from graph_helpers import ROOT
from merge_offline.agents import make_agent
from sumo_bridge.episodes import run_episode
from sumo_bridge.simulation import MergeSimulation

pytestmark = pytest.mark.graph


@pytest.fixture(scope="module")
def artefact(tmp_path_factory):
    """A small deterministic policy: the real artefact format, untrained weights (CI needs no training)."""
    from ddpg_policy.artefact import write_artefact
    from ddpg_policy.policy import JerkActor
    torch.manual_seed(3)
    actor = JerkActor()
    with torch.no_grad():
        actor.layers[-1].weight.mul_(0.05)  # small jerks, so both planners get their turn
    d = tmp_path_factory.mktemp("policy")
    write_artefact(actor, d, {"traffic_model": "test", "seed": 3})
    return d


def run_graph(agent: str, traffic: str, episodes: int, seed: int, model_dir, out, extra=()) -> dict:
    cmd = [sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", agent, "--traffic", traffic,
           "--episodes", str(episodes), "--seed", str(seed), "--json", str(out), "--timeout", "240",
           "--param", f"ddpg_policy:model_dir:={model_dir}",
           # generous deadlines: this test is about equal decisions, not timing on a loaded 2-core machine
           "--deadline", "5.0", "--param", "supervisor:input_deadline:=3.0",
           "--param", "supervisor_st:input_deadline:=3.0", *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("agent", ["combined", pytest.param("st", marks=pytest.mark.slow)])
def test_graph_matches_in_process(agent, artefact, tmp_path):
    traffic, episodes, seed = "medium", 2, 40
    graph = run_graph(agent, traffic, episodes, seed, artefact, tmp_path / "graph.json")
    sim = MergeSimulation()
    local_agent = make_agent(agent, model_dir=artefact)
    local = [run_episode(sim, local_agent, traffic, s) for s in range(seed, seed + episodes)]
    sim.close()
    assert len(graph["episodes"]) == episodes
    for g, l in zip(graph["episodes"], local):
        assert g["seed"] == l["seed"]
        assert g["fallback_commands"] == 0 and g["rejected_commands"] == 0
        assert (g["outcome"], g["ticks"]) == (l["outcome"], l["ticks"])
        assert g["mean_abs_jerk"] == pytest.approx(l["mean_abs_jerk"], abs=1e-9)
        assert (math.isnan(g["time_to_merge"]) and math.isnan(l["time_to_merge"])) or \
            g["time_to_merge"] == pytest.approx(l["time_to_merge"], abs=1e-9)
        if agent == "combined":   # the same rule decided every tick (the bridge's counts vs the in-process agent's)
            assert g["rules"] == l["rules"]


@pytest.mark.slow   # the quick suite holds the sensor in process (test/sumo_bridge/test_sensor.py)
def test_under_a_noisy_sensor_the_graph_sees_and_decides_what_the_in_process_agent_does(artefact, tmp_path):
    """The bridge's sensor model draws from the episode's seed: the graph's nodes are shown the same noisy world
    states as the in-process agent, decide the same, and the truth's metrics agree."""
    traffic, seed = "heavy", 41
    graph = run_graph("combined", traffic, 1, seed, artefact, tmp_path / "graph.json",
                      ["--param", "sumo_bridge:sensor_model:=strong"])
    sim = MergeSimulation(sensor="strong")
    local = run_episode(sim, make_agent("combined", model_dir=artefact), traffic, seed)
    sim.close()
    sim = MergeSimulation(sensor="perfect")
    perfect = run_episode(sim, make_agent("combined", model_dir=artefact), traffic, seed)
    sim.close()
    g = graph["episodes"][0]
    assert g["mean_abs_jerk"] != pytest.approx(perfect["mean_abs_jerk"], abs=1e-6)   # the noise was there
    assert g["fallback_commands"] == 0 and g["rejected_commands"] == 0
    assert (g["outcome"], g["ticks"], g["rules"]) == (local["outcome"], local["ticks"], local["rules"])
    assert g["mean_abs_jerk"] == pytest.approx(local["mean_abs_jerk"], abs=1e-9)
    assert g["min_gap"] == pytest.approx(local["min_gap"], abs=1e-9)


def test_the_policy_nodes_traffic_switch_decides_as_the_in_process_one(tmp_path):
    """Two small policies behind the traffic switch, one trained (by its signature) on the medium model's traffic:
    until the switch has seen 150 headways no policy is trusted (ST alone, rl_unavailable), then the medium one
    drives. The graph's policy node and supervisor make the same choice and decisions as the in-process agent."""
    from ddpg_policy.artefact import write_artefact
    from ddpg_policy.policy import JerkActor
    from ddpg_policy.switching import SwitchingPolicy
    from merge_offline.agents import CombinedAgent
    from merge_world.traffic_sensing import SwitchParams
    from sumo_bridge.scenario import traffic_model
    dirs = []
    for seed, trained_on in ((3, "medium"), (4, "fast")):
        torch.manual_seed(seed)
        actor = JerkActor()
        with torch.no_grad():
            actor.layers[-1].weight.mul_(0.05)
        d = tmp_path / trained_on
        write_artefact(actor, d, {"traffic_model": trained_on, "seed": seed,
                                  "traffic_signature": traffic_model(trained_on).signature()})
        dirs.append(str(d))
    traffic, seed = "medium", 42
    graph = run_graph("combined", traffic, 1, seed, dirs[0], tmp_path / "graph.json",
                      ["--param", "ddpg_policy:switch:=true", "--param", f"ddpg_policy:switch_models:=[{','.join(dirs)}]",
                       "--param", "ddpg_policy:switch_min_headways:=150"])
    sim = MergeSimulation()
    agent = CombinedAgent(switch=SwitchingPolicy(dirs, SwitchParams(min_headways=150)))
    local = run_episode(sim, agent, traffic, seed)
    sim.close()
    assert set(local["policies"]) == {"none", "medium"} and local["rules"]["rl_unavailable"] == local["policies"]["none"]
    g = graph["episodes"][0]
    assert g["fallback_commands"] == 0 and g["rejected_commands"] == 0
    assert (g["outcome"], g["ticks"], g["rules"]) == (local["outcome"], local["ticks"], local["rules"])
    assert g["mean_abs_jerk"] == pytest.approx(local["mean_abs_jerk"], abs=1e-9)


@pytest.mark.slow
def test_the_product_agent_in_the_graph_decides_as_in_process(tmp_path):
    """The graph's product agent (the shipped policies behind the switch, Algorithm 1 with liveness) and
    make_agent("product"), on two traffic models (the switch's first ticks there can have no policy yet)."""
    for traffic, seed in (("medium", 43), ("fast", 44)):
        cmd = [sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", "product", "--traffic", traffic,
               "--episodes", "1", "--seed", str(seed), "--json", str(tmp_path / f"{traffic}.json"), "--timeout", "240",
               "--no-record", "--deadline", "5.0", "--param", "supervisor_liveness:input_deadline:=3.0"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        g = json.loads((tmp_path / f"{traffic}.json").read_text())["episodes"][0]
        sim = MergeSimulation()
        local = run_episode(sim, make_agent("product"), traffic, seed)
        sim.close()
        assert g["fallback_commands"] == 0 and g["rejected_commands"] == 0
        assert (g["outcome"], g["ticks"], g["rules"]) == (local["outcome"], local["ticks"], local["rules"])
        assert g["mean_abs_jerk"] == pytest.approx(local["mean_abs_jerk"], abs=1e-9)
