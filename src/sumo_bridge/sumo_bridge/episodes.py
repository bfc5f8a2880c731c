"""Run whole episodes in one process: the loop that evaluation, training checks and the graph equivalence test share."""
from __future__ import annotations

from typing import Protocol

from .simulation import MergeSimulation
from .world import WorldSnapshot


class Agent(Protocol):
    """Anything that turns a world snapshot into the ego's jerk command (m/s^3)."""
    name: str

    def reset(self) -> None: ...

    def act(self, snapshot: WorldSnapshot) -> float: ...


def run_episode(sim: MergeSimulation, agent: Agent, traffic: str, seed: int, trace: list | None = None) -> dict:
    """One episode; returns EpisodeMetrics.as_dict() plus the agent name. ``trace`` collects (tick, jerk) if given."""
    snap = sim.reset(traffic, seed)
    agent.reset()
    while True:
        jerk = float(agent.act(snap))
        if trace is not None:
            trace.append((snap.tick, jerk))
        res = sim.step(jerk)
        snap = res.snapshot
        if res.done:
            break
    out = sim.metrics.as_dict()
    out["agent"] = agent.name
    return out
