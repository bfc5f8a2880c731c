"""Traffic sensing: estimate the highway's traffic online from the world states of an episode, and choose the shipped
policy trained on the nearest traffic model, or none (the paper's future work, Section VII).

A traffic model is, for the policy, a desired speed and a range of front-to-front time headways between consecutive
highway cars (sumo_bridge's traffic_models.yaml; every shipped artefact records its own as ``traffic_signature``).
Both are what the ego can see: each tick gives the speed of every highway car in sensor range, and each pair of
consecutive cars (by s) a headway (s_lead - s_follower) / v_follower. The estimate is the median of every sample of
the episode so far: cars that brake for the ego, a dropped detection (which doubles one headway) and sensor noise
move a median little.

The choice: a policy fits when the sensed speed is within ``speed_tolerance`` (relative) of its own and the sensed
headway within ``headway_tolerance`` of its range; of the policies that fit, the nearest in (speed, headway), each
axis scaled by its tolerance, is chosen. None fits, or too few headways seen yet (``min_headways``): no policy, and
the supervisor runs the ST planner alone. A choice is re-made each tick from the growing sample: the estimate
settles within a few ticks and then stays. The tolerances were set on validation seeds (docs/traffic_switch.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .config import check
from .world import WorldSnapshot

MIN_SPEED_FOR_HEADWAY = 1.0   # m/s: below it a time headway is not defined (a queue), only its speed sample counts


@dataclass(frozen=True)
class TrafficSignature:
    """What a policy was trained on: the highway cars' desired speed and the range of their time headways."""
    speed: float          # m/s
    headway_min: float    # s, front to front
    headway_max: float    # s

    def __post_init__(self) -> None:
        for name in ("speed", "headway_min", "headway_max"):
            v = getattr(self, name)
            check(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                  f"traffic signature: {name} must be a finite number > 0, got {v!r}")
        check(self.headway_min <= self.headway_max, f"traffic signature: headway_min {self.headway_min} > "
                                                    f"headway_max {self.headway_max}")

    @classmethod
    def from_dict(cls, d: dict, where: str = "traffic signature") -> "TrafficSignature":
        check(isinstance(d, dict), f"{where}: expected a mapping with speed, headway_min, headway_max")
        unknown = set(d) - {"speed", "headway_min", "headway_max"}
        check(not unknown, f"{where}: unknown keys {sorted(unknown)}")
        missing = {"speed", "headway_min", "headway_max"} - set(d)
        check(not missing, f"{where}: missing keys {sorted(missing)}")
        return cls(**d)

    def as_dict(self) -> dict:
        return {"speed": self.speed, "headway_min": self.headway_min, "headway_max": self.headway_max}


@dataclass(frozen=True)
class SwitchParams:
    speed_tolerance: float = 0.2     # relative: a policy fits sensed speeds within +-20% of its training speed
    headway_tolerance: float = 0.3   # s: ... and sensed headways within 0.3 s of its training range
    min_headways: int = 10           # headway samples before any policy is trusted (until then: ST alone)

    def __post_init__(self) -> None:
        check(0 < self.speed_tolerance < 1, f"speed_tolerance must be in (0, 1), got {self.speed_tolerance}")
        check(self.headway_tolerance > 0, f"headway_tolerance must be > 0, got {self.headway_tolerance}")
        check(self.min_headways >= 1, f"min_headways must be >= 1, got {self.min_headways}")


@dataclass
class TrafficEstimate:
    """The samples of one episode; ``observe`` once per tick, ``reset`` per episode."""
    speeds: list[float] = field(default_factory=list)
    headways: list[float] = field(default_factory=list)

    def reset(self) -> None:
        self.speeds.clear()
        self.headways.clear()

    def observe(self, snap: WorldSnapshot) -> None:
        others = snap.others          # sorted by s (WorldSnapshot's contract)
        for i, car in enumerate(others):
            self.speeds.append(car.speed)
            if i + 1 < len(others) and car.speed >= MIN_SPEED_FOR_HEADWAY:
                self.headways.append((others[i + 1].s - car.s) / car.speed)

    @property
    def speed(self) -> float:
        """m/s, the median highway speed seen (nan before any car)."""
        return _median(self.speeds)

    @property
    def headway(self) -> float:
        """s, the median front-to-front time headway seen (nan before any pair of cars)."""
        return _median(self.headways)


def _median(xs: list[float]) -> float:
    if not xs:
        return math.nan
    ys = sorted(xs)
    n = len(ys)
    return ys[n // 2] if n % 2 else 0.5 * (ys[n // 2 - 1] + ys[n // 2])


def fit_distance(speed: float, headway: float, sig: TrafficSignature, params: SwitchParams) -> float:
    """How far sensed (speed, headway) lies from a policy's training traffic, each axis in units of its tolerance
    (from the training speed; from the headway range's centre, the half-width added to the tolerance); inf when the
    policy does not fit: speed beyond the tolerance, or headway beyond the range by more than the tolerance."""
    dv = abs(speed - sig.speed) / (params.speed_tolerance * sig.speed)
    half = 0.5 * (sig.headway_max - sig.headway_min)
    dh = abs(headway - 0.5 * (sig.headway_min + sig.headway_max)) / (half + params.headway_tolerance)
    if dv > 1.0 or dh > 1.0:
        return math.inf
    return math.hypot(dv, dh)


def choose_policy(estimate: TrafficEstimate, catalog: dict[str, TrafficSignature],
                  params: SwitchParams = SwitchParams()) -> str | None:
    """The name of the catalog's policy whose training traffic fits the estimate best, or None (no policy fits, or
    too few headways seen). Ties go to the first name in sorted order, so the choice never depends on dict order."""
    if len(estimate.headways) < params.min_headways:
        return None
    speed, headway = estimate.speed, estimate.headway
    best, best_d = None, math.inf
    for name in sorted(catalog):
        d = fit_distance(speed, headway, catalog[name], params)
        if d < best_d:
            best, best_d = name, d
    return best


class PolicySwitch:
    """The switch of one agent: the catalog of policies' training traffic, and the estimate of the episode running.
    ``observe`` takes each world state the agent acts on and returns the chosen name (or None); a state of an
    episode or tick already observed is not counted again (a node can see a tick twice), a new episode id starts a
    new estimate."""

    def __init__(self, catalog: dict[str, TrafficSignature], params: SwitchParams = SwitchParams()):
        check(len(catalog) > 0, "the traffic switch needs at least one policy")
        self.catalog, self.params = dict(catalog), params
        self.estimate = TrafficEstimate()
        self._last: tuple[int, int] | None = None

    def reset(self) -> None:
        self.estimate.reset()
        self._last = None

    def observe(self, snap: WorldSnapshot) -> str | None:
        if self._last is None or snap.episode_id != self._last[0]:
            self.reset()
        if self._last is None or snap.tick > self._last[1]:
            self.estimate.observe(snap)
            self._last = (snap.episode_id, snap.tick)
        return choose_policy(self.estimate, self.catalog, self.params)
