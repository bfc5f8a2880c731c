"""The paper's 20-component observation (Section VI), scaled as the authors' code scaled it.

[ego x, ego y, ego speed, ego accel] then, for the two closest highway cars ahead of the ego (larger x) and the two
closest behind it, within the sensor range: [dx, dv, accel, present]; absent cars are all zeros.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .world import WorldSnapshot


@dataclass(frozen=True)
class ObservationSpec:
    name: str = "paper20-v1"
    size: int = 20
    cars_ahead: int = 2
    cars_behind: int = 2
    x_scale: float = 300.0    # m
    y_scale: float = 100.0    # m
    speed_scale: float = 30.0  # m/s
    accel_scale: float = 9.0   # m/s^2
    dx_scale: float = 125.0    # m (the sensor range)

    def as_dict(self) -> dict:
        return asdict(self)


PAPER_SPEC = ObservationSpec()


def build_observation(snap: WorldSnapshot, spec: ObservationSpec = PAPER_SPEC) -> np.ndarray:
    e = snap.ego
    obs = np.zeros(spec.size, dtype=np.float32)
    obs[:4] = (e.x / spec.x_scale, e.y / spec.y_scale, e.speed / spec.speed_scale, e.accel / spec.accel_scale)
    r2 = snap.sensor_range ** 2
    ahead, behind = [], []
    for c in snap.others:
        dx = c.x - e.x
        if dx * dx + (c.y - e.y) ** 2 > r2:
            continue
        (ahead if dx > 0 else behind).append((abs(dx), dx, c))
    ahead.sort(key=lambda t: t[0])
    behind.sort(key=lambda t: t[0])
    slots = ahead[:spec.cars_ahead] + [None] * (spec.cars_ahead - len(ahead[:spec.cars_ahead])) \
        + behind[:spec.cars_behind] + [None] * (spec.cars_behind - len(behind[:spec.cars_behind]))
    for k, item in enumerate(slots):
        if item is None:
            continue
        _, dx, c = item
        i = 4 + 4 * k
        obs[i:i + 4] = (dx / spec.dx_scale, (c.speed - e.speed) / spec.speed_scale, c.accel / spec.accel_scale, 1.0)
    return obs
