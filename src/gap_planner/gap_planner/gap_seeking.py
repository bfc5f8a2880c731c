"""A cheap controller: IDM-style gap seeking along the ego's route (the gap_seeking node, the smallest graph; the
gap planner rolls it out; the benchmark). Every highway car ahead of the ego in path coordinate s is a (virtual) leader, so the ego
slots in behind the first car ahead of it; SUMO's drivers brake for it once it is on the junction."""
from __future__ import annotations

import math
from dataclasses import dataclass

from merge_world.config import check, param
from merge_world.world import WorldSnapshot


@dataclass(frozen=True)
class GapSeekingParams:
    desired_speed: float = param(25.0, "m/s, IDM v0")
    time_gap: float = param(0.8, "s, IDM T")
    standstill_gap: float = param(3.0, "m, IDM s0")
    accel: float = param(2.0, "m/s^2, IDM a")
    comfort_decel: float = param(3.0, "m/s^2, IDM b")
    response: float = param(1.0, "s: jerk = (a_desired - a) / response")
    alongside_distance: float = param(3.0, "m before the merge point from which a car alongside counts as a leader")

    def __post_init__(self) -> None:
        # physical bounds, not just signs: a positive 1e-100 m/s or a 1e300 s gap overflows the IDM terms (the
        # node then sent no command at all, and gap_planner's warm-up died with an OverflowError)
        for name, lo, hi in (("desired_speed", 1.0, 100.0), ("accel", 0.1, 20.0), ("comfort_decel", 0.1, 20.0),
                             ("response", 0.01, 100.0), ("time_gap", 0.0, 10.0), ("standstill_gap", 0.0, 100.0),
                             ("alongside_distance", 0.0, 100.0)):
            value = getattr(self, name)
            check(lo <= value <= hi, f"{name} must be in [{lo:g}, {hi:g}], got {value!r}")


def gap_seeking_jerk(snap: WorldSnapshot, p: GapSeekingParams = GapSeekingParams()) -> float:
    e = snap.ego
    # leader: the first car whose rear is ahead of our front; close to the merge point, also a car alongside us
    # (front ahead, rear behind), which we must fall in behind. On the route only the part past the merge counts.
    near_merge = e.s > snap.merge_s - p.alongside_distance
    lead = next((c for c in snap.others if c.s - (0.0 if near_merge else c.length) > e.s), None)
    free = 1.0 - (e.speed / p.desired_speed) ** 4
    if lead is None:
        a_des = p.accel * free
    else:
        rear = max(lead.s - lead.length, snap.merge_s) if lead.s > snap.merge_s else lead.s - lead.length
        gap = max(rear - e.s, 0.1)
        s_star = p.standstill_gap + max(0.0, e.speed * p.time_gap
                                        + e.speed * (e.speed - lead.speed) / (2 * math.sqrt(p.accel * p.comfort_decel)))
        a_des = p.accel * (free - (s_star / gap) ** 2)
    return (a_des - e.accel) / p.response
