"""The gap follower as a planner: the IDM-style gap-seeking controller (gap_planner.gap_seeking) rolled out over a
horizon through the prediction model f-hat, so it yields a whole speed profile like the ST planner's.

The plan is feasible when no predicted state along it comes closer than d_min (centre distance, Algorithm 1's
IsUnsafe) to a car on the ego's route. It is a deliberately different planner, not a good one: it does not search,
it follows the first car ahead in path coordinate (the built-in controller crashes in 5-40% of episodes alone).
"""
from __future__ import annotations

from dataclasses import dataclass

from merge_world.config import check
from merge_world.rollout import PolicyRollout, policy_rollout
from merge_world.world import WorldSnapshot, min_centre_clearance

from .gap_seeking import GapSeekingParams, gap_seeking_jerk


@dataclass(frozen=True)
class GapPlannerConfig:
    horizon_ticks: int = 25      # profile length (25 ticks = 5 s, the ST planner's horizon)
    d_min: float = 5.1           # m, centre distance below which a predicted state makes the plan infeasible
    desired_speed: float = 25.0  # m/s, IDM v0
    time_gap: float = 0.8        # s, IDM T

    def __post_init__(self) -> None:
        check(self.horizon_ticks >= 1, "horizon_ticks must be >= 1")
        check(self.d_min >= 0, "d_min must be >= 0")
        check(self.time_gap > 0, "time_gap must be > 0")
        GapSeekingParams(desired_speed=self.desired_speed, time_gap=self.time_gap)   # the controller's bounds


class GapPlanner:
    def __init__(self, config: GapPlannerConfig = GapPlannerConfig(), vehicle=None) -> None:
        self.config = config
        self.vehicle = vehicle    # the shared vehicle model (None: the paper's)
        self.ctrl = GapSeekingParams(desired_speed=config.desired_speed, time_gap=config.time_gap)

    def plan(self, snap: WorldSnapshot) -> PolicyRollout:
        """The controller's rollout (t, s, v, a, j, jerk_command), flagged infeasible when it comes too close."""
        roll = policy_rollout(snap, lambda x: gap_seeking_jerk(x, self.ctrl), self.config.horizon_ticks,
                              self.vehicle)
        clearance = min(min_centre_clearance(x) for x in roll.states[1:])
        roll.feasible = clearance >= self.config.d_min
        roll.reason = "" if roll.feasible else f"predicted centre distance {clearance:.2f} m < d_min"
        return roll

