"""The agents the offline tools evaluate, by name: the same core objects the nodes run."""
from __future__ import annotations

from dataclasses import dataclass, field

from sumo_bridge.controllers import GapSeekingParams, gap_seeking_jerk
from sumo_bridge.world import WorldSnapshot

AGENTS = ("st", "rl", "combined", "gap_seeking")


@dataclass
class GapSeekingAgent:
    params: GapSeekingParams = field(default_factory=GapSeekingParams)
    name: str = "gap_seeking"

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return gap_seeking_jerk(snapshot, self.params)


class STAgent:
    """The ST planner alone: plan every tick, apply the plan's first jerk (the paper's 'ST Solver' column)."""
    name = "st"

    def __init__(self, config=None):
        from st_planner.planner import STPlanner
        self.planner = STPlanner(config)

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return self.planner.plan(snapshot).jerk_command


class RLAgent:
    """The DDPG policy alone (the paper's 'RL' column): jerk = pi(observation)."""
    name = "rl"

    def __init__(self, model_dir):
        from ddpg_policy.artefact import load_policy
        self.policy = load_policy(model_dir)

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return self.policy(snapshot)


class CombinedAgent:
    """Algorithm 1: the RL policy, supervised by the ST planner (the paper's 'Combined' column)."""
    name = "combined"

    def __init__(self, model_dir, st_config=None, supervisor_config=None):
        from ddpg_policy.artefact import load_policy
        from st_planner.planner import STPlanner

        from .algorithm1 import SupervisorConfig
        self.policy = load_policy(model_dir)
        self.planner = STPlanner(st_config)
        self.cfg = supervisor_config or SupervisorConfig()
        self.rules: dict[str, int] = {}

    def reset(self) -> None:
        self.rules = {}

    def act(self, snapshot: WorldSnapshot) -> float:
        from .algorithm1 import decide
        d = decide(snapshot, self.policy, self.planner.plan, self.cfg)
        self.rules[d.rule] = self.rules.get(d.rule, 0) + 1
        return d.jerk


def default_model_dir(trained_on: str):
    from sumo_bridge.config import repo_root
    return repo_root() / "models" / trained_on


def make_agent(name: str, **options):
    """options: st_config, supervisor_config, model_dir (or trained_on: a traffic model whose shipped weights to use)."""
    if name == "st":
        return STAgent(options.get("st_config"))
    if name == "gap_seeking":
        return GapSeekingAgent()
    if name in ("rl", "combined"):
        model_dir = options.get("model_dir") or default_model_dir(options.get("trained_on") or "heavy")
        if name == "rl":
            return RLAgent(model_dir)
        return CombinedAgent(model_dir, options.get("st_config"), options.get("supervisor_config"))
    raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENTS)}")
