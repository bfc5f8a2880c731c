"""A jerk policy rolled out n ticks through f-hat: the RL policy's planned trajectory (the first lines of
Algorithm 1), and any controller turned into a speed profile (gap_planner)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .prediction import rollout_world
from .world import WorldSnapshot


@dataclass
class PolicyRollout:
    t: np.ndarray          # s from now, tick grid, t[0] = 0
    s: np.ndarray          # m, ego path coordinate
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray          # applied jerk over the interval ending at each sample, j[0] = 0
    commands: list[float]  # the policy's commands u_0..u_{n-1}
    jerk_command: float    # u_0
    feasible: bool = True
    reason: str = ""
    cost: float = float("nan")
    states: list = field(default_factory=list)  # x_0..x_n, the predicted worlds (WorldSnapshot)


def policy_rollout(x0: WorldSnapshot, policy, n: int, model=None) -> PolicyRollout:
    """x_0..x_n under f-hat with the ego driven by ``policy(x_i)``; ``model``: the vehicle model (default the
    paper's)."""
    states, commands, _, _ = rollout_world(x0, n, lambda i, x: policy(x), x0.dt, model)
    a = np.array([x.ego.accel for x in states])
    j = np.concatenate([[0.0], np.diff(a) / x0.dt])
    return PolicyRollout(t=np.arange(n + 1) * x0.dt, s=np.array([x.ego.s for x in states]),
                         v=np.array([x.ego.speed for x in states]), a=a, j=j, commands=commands,
                         jerk_command=commands[0], states=states)
