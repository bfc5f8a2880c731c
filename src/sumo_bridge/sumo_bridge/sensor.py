"""The bridge's sensor model: what the planners and the policy see of the highway cars, from the simulation's ground
truth. The ego's own state (odometry) is exact; the truth itself, the episode's metrics and outcome never see the
noise.

Per tick, from the truth's cars (already within the sensor range):
1. latency: the cars as they were ``latency_ticks`` ticks ago (the oldest tick of the episode until there are
   that many), each at its position, speed and acceleration then;
2. dropped detections: each car is missing with probability ``drop_prob``, independently per tick;
3. noise: front position (s, and x with it: the highway is straight along +x) + N(0, position_sd), speed +
   N(0, speed_sd) (clipped at 0), acceleration + N(0, accel_sd);
then a car that its latency or its noise puts beyond the sensor range of the ego as it is now is not reported, and
the cars are sorted by s again, as a world state's are. Every draw comes from the episode's sensor generator,
a child of the episode's seed of its own (the traffic's and the ego's draws are unchanged by it).

The models by name are in config/sensor_models.yaml; "perfect" (all zero) is the paper's sensing and returns the
truth itself.
"""
from __future__ import annotations

import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from merge_world.config import ConfigError, check, from_dict, load_yaml
from merge_world.world import VehicleState, WorldSnapshot, in_sensor_range

SENSOR_ENV = "MERGE_SENSOR_MODEL"   # the sensor model's name for every process of a run (the tools' --sensor)


@dataclass(frozen=True)
class SensorModel:
    name: str = "perfect"
    position_sd: float = 0.0     # m, along the route
    speed_sd: float = 0.0        # m/s
    accel_sd: float = 0.0        # m/s^2
    latency_ticks: int = 0       # the cars seen are this many ticks old
    drop_prob: float = 0.0       # probability that a car is missing from a tick's world state

    def __post_init__(self) -> None:
        check(all(0 <= x <= 100 for x in (self.position_sd, self.speed_sd, self.accel_sd)),
              "position_sd, speed_sd and accel_sd must be in [0, 100]")
        check(0 <= self.latency_ticks <= 50, "latency_ticks must be in [0, 50]")
        check(0 <= self.drop_prob < 1, "drop_prob must be in [0, 1)")

    @property
    def perfect(self) -> bool:
        return not (self.position_sd or self.speed_sd or self.accel_sd or self.latency_ticks or self.drop_prob)


def sensor_models_file() -> Path:
    from .scenario import config_file
    return config_file("sensor_models.yaml")


def load_sensor_models(path: str | Path | None = None) -> dict[str, SensorModel]:
    path = Path(path) if path else sensor_models_file()
    data = load_yaml(path)
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"{path}: expected a mapping of sensor model names")
    out = {}
    for name, body in data.items():
        try:
            out[str(name)] = from_dict(SensorModel, {"name": str(name), **(body or {})}, f"sensor_models.{name}")
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
    return out


def sensor_model(name: str | SensorModel | None = None) -> SensorModel:
    """A sensor model by name (default: $MERGE_SENSOR_MODEL, else perfect)."""
    if isinstance(name, SensorModel):
        return name
    name = name or os.environ.get(SENSOR_ENV) or "perfect"
    models = load_sensor_models()
    if name not in models:
        raise ConfigError(f"unknown sensor model {name!r}; known: {', '.join(models)}")
    return models[name]


class Sensor:
    """One episode's sensing: ``observe(truth)`` each tick, in order, after ``reset(rng)``."""

    def __init__(self, model: SensorModel):
        self.model = model
        self._past: deque = deque(maxlen=model.latency_ticks + 1)
        self._rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        self._past.clear()
        self._rng = rng

    def observe(self, truth: WorldSnapshot) -> WorldSnapshot:
        m = self.model
        if m.perfect:
            return truth
        self._past.append(truth.others)
        cars = self._past[0]           # latency_ticks ago, or the oldest this episode has
        rng = self._rng
        n = len(cars)
        keep = rng.random(n) >= m.drop_prob
        ds = rng.normal(0.0, m.position_sd, n) if m.position_sd else np.zeros(n)
        dv = rng.normal(0.0, m.speed_sd, n) if m.speed_sd else np.zeros(n)
        da = rng.normal(0.0, m.accel_sd, n) if m.accel_sd else np.zeros(n)
        seen = [VehicleState(c.id, c.x + float(ds[i]), c.y, c.s + float(ds[i]), max(c.speed + float(dv[i]), 0.0),
                             c.accel + float(da[i]), c.length) for i, c in enumerate(cars) if keep[i]]
        e = truth.ego
        seen = sorted((c for c in seen if in_sensor_range(c.x, c.y, e.x, e.y, truth.sensor_range)),
                      key=lambda c: c.s)
        return WorldSnapshot(time=truth.time, tick=truth.tick, episode_id=truth.episode_id, merge_s=truth.merge_s,
                             goal_s=truth.goal_s, ego=truth.ego, others=tuple(seen), dt=truth.dt,
                             sensor_range=truth.sensor_range, path=truth.path, conflict_s=truth.conflict_s)
