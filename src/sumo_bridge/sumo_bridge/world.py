"""ROS-free world snapshot: what the bridge publishes each tick and what every planner consumes.

Frames and units
- x, y: SUMO network frame (m), front-bumper centre. The highway runs along +x; the merge node is at (0, 0).
- s: path coordinate of the front bumper along the ego's route (ramp, junction, highway), 0 at the ego's start.
  Highway cars are projected onto the same coordinate: past the merge point the ego's route *is* the highway.
- A highway car occupies [s - length, s]; only the part beyond ``merge_s`` lies on the ego's route.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class VehicleState:
    id: str
    x: float          # m
    y: float          # m
    s: float          # m, front bumper along the ego's route
    speed: float      # m/s
    accel: float      # m/s^2
    length: float = 5.0  # m

    def moved(self, ds: float, speed: float, accel: float, path: "EgoPath | None" = None) -> "VehicleState":
        """The same vehicle advanced by ds along its lane (x shifts with s on the straight highway)."""
        s = self.s + ds
        if path is not None:
            x, y = path.xy(s)
        else:
            x, y = self.x + ds, self.y
        return replace(self, x=float(x), y=float(y), s=float(s), speed=float(speed), accel=float(accel))


@dataclass(frozen=True)
class EgoPath:
    """Polyline of the ego's route: maps path coordinate s to (x, y)."""
    s_points: np.ndarray  # (n,) increasing
    x_points: np.ndarray  # (n,)
    y_points: np.ndarray  # (n,)

    def xy(self, s: float) -> tuple[float, float]:
        return (float(np.interp(s, self.s_points, self.x_points)),
                float(np.interp(s, self.s_points, self.y_points)))


@dataclass(frozen=True)
class WorldSnapshot:
    """One tick of the world: the ego and the highway cars within sensor range, sorted by s."""
    time: float                 # s, simulation time
    tick: int                   # tick index in the episode (0 at reset)
    episode_id: int
    merge_s: float              # m, path coordinate of the merge (conflict) point
    goal_s: float               # m, path coordinate at which the ego counts as merged
    ego: VehicleState
    others: tuple[VehicleState, ...] = field(default_factory=tuple)
    dt: float = 0.2             # s
    sensor_range: float = 125.0  # m
    path: EgoPath | None = None  # ego route geometry (not sent over ROS; rebuilt from the network on the far side)

    def on_path(self, v: VehicleState) -> bool:
        """True once any part of a highway car is past the merge point (it then blocks the ego's route)."""
        return v.s > self.merge_s

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(s, speed, accel, length) of the other vehicles as float64 arrays, in ``others`` order."""
        if not self.others:
            z = np.zeros(0)
            return z, z, z, z
        a = np.array([(v.s, v.speed, v.accel, v.length) for v in self.others], dtype=np.float64)
        return a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy(), a[:, 3].copy()


def route_gap(ego_s: float, ego_len: float, car_s: float, car_len: float, merge_s: float) -> float:
    """Bumper-to-bumper gap (m) along the ego's route between the ego and one highway car.

    Only the part of the car beyond ``merge_s`` is on the route; a car wholly before it is no obstacle (inf).
    Negative means the two overlap, i.e. a collision.
    """
    if car_s <= merge_s:
        return float("inf")
    car_rear = max(car_s - car_len, merge_s)
    if car_rear >= ego_s:          # car ahead of the ego
        return car_rear - ego_s
    if car_s <= ego_s - ego_len:   # car behind the ego
        return (ego_s - ego_len) - car_s
    return -min(car_s - (ego_s - ego_len), ego_s - car_rear)  # overlap depth


def validate_snapshot(snap: WorldSnapshot) -> None:
    """Raise ValueError naming the field and vehicle when a snapshot cannot be planned on."""
    import math
    for name in ("time", "merge_s", "goal_s", "dt", "sensor_range"):
        if not math.isfinite(getattr(snap, name)):
            raise ValueError(f"world state: {name} is not finite ({getattr(snap, name)!r})")
    if snap.dt <= 0:
        raise ValueError(f"world state: dt must be > 0, got {snap.dt!r}")
    seen = set()
    for role, v in [("ego", snap.ego)] + [("vehicle", c) for c in snap.others]:
        for name in ("x", "y", "s", "speed", "accel", "length"):
            val = getattr(v, name)
            if not math.isfinite(val):
                raise ValueError(f"world state: {role} {v.id!r} field {name} is not finite ({val!r})")
        if v.speed < 0:
            raise ValueError(f"world state: {role} {v.id!r} has negative speed {v.speed!r}")
        if v.length <= 0:
            raise ValueError(f"world state: {role} {v.id!r} has non-positive length {v.length!r}")
        if v.id in seen:
            raise ValueError(f"world state: duplicate vehicle id {v.id!r}")
        seen.add(v.id)
