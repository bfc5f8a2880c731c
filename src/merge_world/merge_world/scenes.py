"""Synthetic snapshots for tests, warm-up and benchmarks (ego on the ramp, one-lane highway)."""
from __future__ import annotations

import numpy as np

from .world import VehicleState, WorldSnapshot

MERGE_S = 161.5
GOAL_S = 211.5


def make_snapshot(ego_s: float = 0.0, ego_v: float = 15.0, ego_a: float = 0.0, cars=(), merge_s: float = MERGE_S,
                  goal_s: float = GOAL_S, ego_len: float = 5.0, time: float = 0.0, tick: int = 0,
                  conflict_s: float = 0.0, dt: float = 0.2) -> WorldSnapshot:
    """cars: iterable of (s, speed) or (s, speed, length), s in the ego's route coordinate."""
    others = []
    for n, c in enumerate(cars):
        s, v = float(c[0]), float(c[1])
        length = float(c[2]) if len(c) > 2 else 5.0
        others.append(VehicleState(id=f"car{n}", x=s - merge_s, y=0.0, s=s, speed=v, accel=0.0, length=length))
    others.sort(key=lambda o: o.s)
    ego = VehicleState(id="ego", x=min(ego_s - merge_s, 0.0), y=min(ego_s - merge_s, 0.0) * 0.1, s=float(ego_s),
                       speed=float(ego_v), accel=float(ego_a), length=ego_len)
    return WorldSnapshot(time=time, tick=tick, episode_id=0, merge_s=merge_s, goal_s=goal_s, ego=ego,
                         others=tuple(others), conflict_s=conflict_s, dt=dt)


def warmup_snapshot(dt: float = 0.2) -> WorldSnapshot:
    """The scene the nodes plan once before they subscribe (lazy imports and JIT compiles of a first call): the ego
    10 m before the merge at 10 m/s, a car just behind the merge point and one 8.5 m past it."""
    return make_snapshot(ego_s=150.0, ego_v=10.0, cars=[(170.0, 7.0), (158.0, 7.0)], dt=dt)


def random_scene(rng: np.random.Generator, ego_a: float | None = None) -> WorldSnapshot:
    """Ego 0..160 m before the merge, a platoon at 7..15 m/s spaced 1.2..2.0 s (headway), within sensor range."""
    dist = rng.uniform(0.0, 160.0)
    ego_s = MERGE_S - dist
    ego_v = rng.uniform(5.0, 25.0)
    a = float(rng.uniform(-2.0, 2.0)) if ego_a is None else ego_a
    v_p = rng.uniform(7.0, 15.0)
    cars = []
    s = MERGE_S + rng.uniform(-60.0, 80.0)
    while s > ego_s - 125.0:
        if s < ego_s + 125.0:
            cars.append((s, float(np.clip(v_p + rng.normal(0, 0.5), 0.0, 30.0))))
        s -= 5.0 + v_p * rng.uniform(1.2, 2.0)
    return make_snapshot(ego_s=ego_s, ego_v=ego_v, ego_a=a, cars=cars)
