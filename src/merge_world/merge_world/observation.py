"""The paper's 20-component observation (Section VI), scaled as the authors' code scaled it.

[ego x, ego y, ego speed, ego accel] then, for the two closest highway cars ahead of the ego (larger x) and the two
closest behind it, within the sensor range: [dx, dv, accel, present]; absent cars are all zeros.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from .config import check
from .world import WorldSnapshot, car_columns, validate_snapshot


def slots_problem(spec) -> str | None:
    """Why ``spec``'s sizes cannot hold its cars (None: they can): the kernel writes 4 + 4 * (ahead + behind) floats."""
    ahead, behind, size = spec.cars_ahead, spec.cars_behind, spec.size
    if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in (ahead, behind, size)):
        return f"size, cars_ahead and cars_behind must be integers >= 0, got {size!r}, {ahead!r}, {behind!r}"
    if size < 4 + 4 * (ahead + behind):
        return f"size {size} has no room for the ego and {ahead} + {behind} cars"
    return None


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

    def __post_init__(self) -> None:
        problem = slots_problem(self)
        check(problem is None, f"observation: {problem}")

    def as_dict(self) -> dict:
        return asdict(self)


PAPER_SPEC = ObservationSpec()


def build_observation(snap: WorldSnapshot, spec: ObservationSpec = PAPER_SPEC) -> np.ndarray:
    """The observation of a snapshot (refused, naming the field, when the snapshot is not valid)."""
    validate_snapshot(snap)
    if spec is not PAPER_SPEC and (problem := slots_problem(spec)) is not None:   # a spec that skipped its check
        raise ValueError(f"observation spec: {problem}")
    e = snap.ego
    _, speed, accel, _, x, y = car_columns(snap)
    obs = np.zeros(spec.size, dtype=np.float32)
    _observation(float(e.x), float(e.y), float(e.speed), float(e.accel), x, y, speed, accel,
                 float(snap.sensor_range ** 2), _TWO, spec.cars_ahead, spec.cars_behind,
                 float(spec.x_scale), float(spec.y_scale), float(spec.speed_scale), float(spec.accel_scale),
                 float(spec.dx_scale), obs)
    return obs


_TWO = 2.0   # an argument, not a literal: the kernel's dy ** 2 is then libm's pow, as Python's float ** 2 is


@njit(cache=True)
def _observation(ex, ey, ev, ea, x, y, speed, accel, r2, two, n_ahead, n_behind, x_scale, y_scale, speed_scale,
                 accel_scale, dx_scale, obs):
    """The observation into ``obs`` (zeros). A car is seen when dx^2 + dy^2 <= r2; the nearest n_ahead cars ahead
    (dx > 0) and n_behind behind by |dx|, the first in ``others`` order among equals (a stable sort's choice)."""
    obs[0] = ex / x_scale
    obs[1] = ey / y_scale
    obs[2] = ev / speed_scale
    obs[3] = ea / accel_scale
    n = max(n_ahead, n_behind)
    keys = np.full((2, n), np.inf)
    picks = np.full((2, n), -1, dtype=np.int64)
    for m in range(x.shape[0]):
        dx = x[m] - ex
        if dx * dx + abs(y[m] - ey) ** two > r2:   # CPython's float ** takes |base| for an even power, as here
            continue
        side = 0 if dx > 0 else 1
        key = abs(dx)
        for p in range(n_ahead if side == 0 else n_behind):
            if key < keys[side, p]:     # strictly: an equal key stays behind the earlier car
                for q in range(n - 1, p, -1):
                    keys[side, q] = keys[side, q - 1]
                    picks[side, q] = picks[side, q - 1]
                keys[side, p] = key
                picks[side, p] = m
                break
    for side in range(2):
        for p in range(n_ahead if side == 0 else n_behind):
            m = picks[side, p]
            if m < 0:
                continue
            i = 4 + 4 * (p if side == 0 else n_ahead + p)
            obs[i] = (x[m] - ex) / dx_scale
            obs[i + 1] = (speed[m] - ev) / speed_scale
            obs[i + 2] = accel[m] / accel_scale
            obs[i + 3] = 1.0
