"""Run whole episodes in one process: the loop that evaluation, training checks and the graph equivalence test share."""
from __future__ import annotations

import math
from typing import Protocol

from .reward import RewardWeights, reward
from .simulation import MergeSimulation
from merge_world.world import WorldSnapshot


class Agent(Protocol):
    """Anything that turns a world snapshot into the ego's jerk command (m/s^3)."""
    name: str

    def reset(self) -> None: ...

    def act(self, snapshot: WorldSnapshot) -> float: ...


def run_episode(sim: MergeSimulation, agent: Agent, traffic: str, seed: int, trace: list | None = None,
                reward_weights: RewardWeights | None = None, episode_id: int | None = None) -> dict:
    """One episode; returns EpisodeMetrics.as_dict() plus the agent name, and with ``reward_weights`` the paper's RL
    return (undiscounted sum of rewards of the clipped commands). ``trace`` collects (tick, jerk) if given.
    ``episode_id``: None continues the simulation's own count."""
    sim.reset(traffic, seed, episode_id=episode_id)
    snap = sim.observation     # what the sensor model shows the agent (the truth when it is perfect)
    if reward_weights is not None and reward_weights.courtesy > 0:
        from merge_world.courtesy import follower_reaction
        follower = follower_reaction(sim.vehicle.follower)
    agent.reset()
    ret = 0.0
    while True:
        jerk = float(agent.act(snap))
        if not math.isfinite(jerk):
            raise ValueError(f"agent {agent.name!r} returned a non-finite jerk {jerk!r} (seed {seed}, tick {snap.tick})")
        if trace is not None:
            trace.append((snap.tick, jerk))
        res = sim.step(jerk)
        if reward_weights is not None:
            imposed = follower.of_snapshot(res.snapshot) if reward_weights.courtesy > 0 else 0.0
            ret += reward(res.outcome, min(max(jerk, sim.limits.jerk_min), sim.limits.jerk_max), reward_weights,
                          imposed)
        snap = res.observation
        if res.done:
            break
    out = sim.metrics.as_dict()
    out["agent"] = agent.name
    if isinstance(getattr(agent, "rules", None), dict):   # Algorithm 1: how many ticks each rule decided
        out["rules"] = dict(sorted(agent.rules.items()))
    if getattr(agent, "switch", None) is not None:   # the traffic switch: how many ticks each policy drove
        out["policies"] = dict(sorted(agent.policies_used.items()))
    if reward_weights is not None:
        out["return"] = ret
    return out


class PolicyAgent:
    """Any callable snapshot -> jerk as an Agent."""

    def __init__(self, policy, name: str = "policy"):
        self.policy, self.name = policy, name

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return self.policy(snapshot)
