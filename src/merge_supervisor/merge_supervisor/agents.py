"""The agents the offline tools evaluate, by name: the same core objects the nodes run."""
from __future__ import annotations

from dataclasses import dataclass, field

from sumo_bridge.controllers import GapSeekingParams, gap_seeking_jerk
from sumo_bridge.world import WorldSnapshot

AGENTS = ("st", "gap_seeking")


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


def make_agent(name: str, **options):
    if name == "st":
        return STAgent(options.get("st_config"))
    if name == "gap_seeking":
        return GapSeekingAgent()
    raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENTS)}")
