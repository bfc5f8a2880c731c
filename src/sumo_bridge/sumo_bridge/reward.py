"""The paper's RL reward r(x, u) = w1 * s(x, u) - w2 - w3 * u^2 (Section VI: w1 = 10, w2 = 0.02, w3 = 0.02)."""
from __future__ import annotations

from dataclasses import dataclass

from .simulation import Outcome


@dataclass(frozen=True)
class RewardWeights:
    success: float = 10.0   # w1: +w1 on merging, -w1 on crashing
    per_step: float = 0.02  # w2: every tick, for a short time to merge
    jerk: float = 0.02      # w3: times the squared jerk command (m/s^3)^2


def reward(outcome: Outcome, jerk: float, w: RewardWeights = RewardWeights()) -> float:
    success = 1.0 if outcome == Outcome.MERGED else -1.0 if outcome == Outcome.CRASHED else 0.0
    return w.success * success - w.per_step - w.jerk * jerk * jerk
