"""The ego's longitudinal kinematics under a jerk command: the one integration the bridge, the planners' prediction
model and the supervisor's rollouts all share, so that a plan executed by the bridge lands where it was planned.

:class:`EgoLimits` is the one type of the ego's limits; its values come from the vehicle model
(``merge_world.vehicle``, ``share/merge_world/config/vehicle_model.yaml``), which every node and tool reads.
"""
from __future__ import annotations

from dataclasses import dataclass

from .config import check


@dataclass(frozen=True)
class EgoLimits:
    speed_max: float = 30.0   # m/s
    accel_min: float = -6.0   # m/s^2
    accel_max: float = 4.5
    jerk_min: float = -5.0    # m/s^3
    jerk_max: float = 5.0
    speed_min: float = 0.0    # m/s

    def __post_init__(self) -> None:
        check(0.0 <= self.speed_min < self.speed_max, "need 0 <= speed_min < speed_max")
        check(self.accel_min < 0 < self.accel_max, "need accel_min < 0 < accel_max")
        check(self.jerk_min < 0 < self.jerk_max, "need jerk_min < 0 < jerk_max")


def ego_step(s: float, v: float, a: float, jerk: float, dt: float, lim: EgoLimits = EgoLimits()
             ) -> tuple[float, float, float, float]:
    """Advance (s, v, a) one tick under ``jerk``; returns (s1, v1, a1, applied_jerk).

    The jerk is clipped to its limits, the resulting acceleration to its limits, the speed to [speed_min, speed_max]; the
    realised acceleration and jerk are then recomputed from the clipped speed (backward differences), and the
    position advances with the new speed (SUMO's Euler update): s1 = s + v1 * dt.
    """
    j = min(max(jerk, lim.jerk_min), lim.jerk_max)
    a1 = min(max(a + j * dt, lim.accel_min), lim.accel_max)
    v1 = min(max(v + a1 * dt, lim.speed_min), lim.speed_max)
    a1 = (v1 - v) / dt
    return s + v1 * dt, v1, a1, (a1 - a) / dt


def braking_jerk(accel: float, decel: float, dt: float, lim: EgoLimits = EgoLimits()) -> float:
    """The jerk that moves the acceleration towards -decel within the jerk limits (the graph's brake fallback)."""
    return min(max((-decel - accel) / dt, lim.jerk_min), lim.jerk_max)
