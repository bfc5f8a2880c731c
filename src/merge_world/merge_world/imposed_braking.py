"""What the ego's merge imposes on the highway cars behind it: one rule for the simulation's episode metrics and for
their recomputation from a recording (merge_recorder.episode_metrics).

From the first tick at which the ego's front bumper is within ``merge_area`` m of the merge point (or past it) to
the end of the episode, each highway car behind the ego is watched. A car is behind the ego when its front bumper,
projected onto the ego's route, is behind the ego's front bumper and at most ``follower_range`` m back. For these
cars the rule records:

  imposed_max_brake    the strongest deceleration of a watched car (m/s^2, >= 0)
  hard_braking_cars    how many distinct watched cars braked harder than ``comfortable_decel``
  imposed_at_limit     whether a watched car braked at ``limit_decel`` (the highway drivers' limit) or harder
  follower_standstill  whether a watched car that was moving came to a standstill (speed below
                       ``standstill_speed``)

Cars ahead of the ego, and braking before the ego reached the merge area, are not counted: the merge did not cause
them. ``max_highway_brake`` (every car, the whole episode) stays the traffic's own figure.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .config import check


@dataclass(frozen=True)
class ImposedBrakingRule:
    merge_area: float = 30.0          # m before the merge point from which the ego is merging
    follower_range: float = 100.0     # m behind the ego's front bumper
    comfortable_decel: float = 3.0    # m/s^2: braking beyond this is "hard"
    limit_decel: float = 6.0          # m/s^2: the highway drivers' deceleration limit (traffic_models.yaml)
    standstill_speed: float = 0.1     # m/s

    def __post_init__(self) -> None:
        check(self.merge_area >= 0 and self.follower_range > 0, "merge_area must be >= 0 and follower_range > 0")
        check(0 < self.comfortable_decel <= self.limit_decel, "need 0 < comfortable_decel <= limit_decel")
        check(self.standstill_speed > 0, "standstill_speed must be > 0")


@dataclass
class ImposedBraking:
    """The rule's running figures over one episode: ``update`` with every tick's state, in order."""
    rule: ImposedBrakingRule = field(default_factory=ImposedBrakingRule)
    merging: bool = False
    imposed_max_brake: float = 0.0
    hard: set = field(default_factory=set)        # ids of the cars that braked hard
    imposed_at_limit: bool = False
    follower_standstill: bool = False
    moving: set = field(default_factory=set)      # ids of the watched cars seen moving

    def update(self, ego_s: float, merge_s: float, others) -> None:
        """``others``: the highway cars (id, s, speed, accel) of one tick."""
        r = self.rule
        if not self.merging:
            self.merging = ego_s >= merge_s - r.merge_area
            if not self.merging:
                return
        for c in others:
            if not ego_s - r.follower_range <= c.s < ego_s:
                continue
            brake = -c.accel
            if brake > self.imposed_max_brake:
                self.imposed_max_brake = brake
            if brake > r.comfortable_decel:
                self.hard.add(c.id)
            if brake >= r.limit_decel - 1e-9:
                self.imposed_at_limit = True
            if c.speed >= r.standstill_speed:
                self.moving.add(c.id)
            elif c.id in self.moving:
                self.follower_standstill = True

    @property
    def hard_braking_cars(self) -> int:
        return len(self.hard)

    def as_dict(self) -> dict:
        return {"imposed_max_brake": self.imposed_max_brake, "hard_braking_cars": self.hard_braking_cars,
                "imposed_at_limit": self.imposed_at_limit, "follower_standstill": self.follower_standstill}
