"""The paper's RL reward r(x, u) = w1 * s(x, u) - w2 - w3 * u^2 (Section VI: w1 = 10, w2 = 0.02, w3 = 0.02), and
the courtesy term (an extension, 0 by default: the paper's reward): - w4 * max(0, b - courtesy_decel)^2 per tick,
b the deceleration the ego imposes on the highway car behind it (merge_world.courtesy, the vehicle model's
follower), the same term the ST planner's cost and Algorithm 1's courtesy check read."""
from __future__ import annotations

import math
from dataclasses import dataclass

from .simulation import Outcome


@dataclass(frozen=True)
class RewardWeights:
    success: float = 10.0   # w1: +w1 on merging, -w1 on crashing
    per_step: float = 0.02  # w2: every tick, for a short time to merge
    jerk: float = 0.02      # w3: times the squared jerk command (m/s^3)^2
    courtesy: float = 0.0   # w4: times the squared imposed deceleration beyond courtesy_decel, (m/s^2)^2
    courtesy_decel: float = 3.0   # m/s^2
    courtesy_cap: float = 6.0     # m/s^2: b is read up to this (the follower's limit; beside the ego it is inf)


def reward(outcome: Outcome, jerk: float, w: RewardWeights = RewardWeights(), imposed: float = 0.0) -> float:
    success = 1.0 if outcome == Outcome.MERGED else -1.0 if outcome == Outcome.CRASHED else 0.0
    r = w.success * success - w.per_step - w.jerk * jerk * jerk
    if w.courtesy > 0:
        over = min(imposed, w.courtesy_cap) - w.courtesy_decel if not math.isnan(imposed) else 0.0
        r -= w.courtesy * max(over, 0.0) ** 2
    return r
