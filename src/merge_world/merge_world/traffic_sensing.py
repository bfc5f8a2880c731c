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

The policies were trained on exact observations, so the observations' quality is part of their domain too. Each car
seen on two consecutive ticks gives a track residual: its position now against the one its previous state predicts
(s + v dt + a dt^2 / 2, stopping at v = 0). Exact world states give residuals near 0 (SUMO moves a car by its own
speed and acceleration: medians <= 0.002 m); a noisy or jittery perception gives residuals of the order of its
position noise (0.5 m sd: medians about 0.5 m). When the median residual exceeds ``max_track_residual``, no policy
fits, whatever the traffic; and none fits before a car has been seen twice (an episode's first state), because
until then nothing says the observations are exact: a policy's command on a noisy first state is what crashed the
fast model's episodes under the strong sensor on validation seeds, where ST alone merged.
"""
from __future__ import annotations

import bisect
import collections
import math
from dataclasses import dataclass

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
    max_track_residual: float = 0.1  # m: median track residual beyond which the observations are not exact enough

    def __post_init__(self) -> None:
        check(0 < self.speed_tolerance <= 1, f"speed_tolerance must be in (0, 1], got {self.speed_tolerance}")
        check(self.headway_tolerance > 0, f"headway_tolerance must be > 0, got {self.headway_tolerance}")
        check(self.min_headways >= 1, f"min_headways must be >= 1, got {self.min_headways}")
        check(self.max_track_residual > 0, f"max_track_residual must be > 0, got {self.max_track_residual}")


MAX_SAMPLES = 20_000   # per estimate and kind: the latest ones (an episode of the project's models sees < 7,000)


class WindowMedian:
    """The latest ``maxlen`` samples and their median, equal to np.median's bit for bit (the middle one, or the
    mean (a + b) / 2 of the middle two), without sorting them again: a sorted copy is kept beside the window, so a
    tick's samples cost a binary search each and the median a lookup, where np.median re-partitioned every sample
    of the episode on every tick."""

    def __init__(self, maxlen: int) -> None:
        check(maxlen >= 1, f"a sample window needs room for at least one sample, got maxlen {maxlen}")
        self._window: collections.deque = collections.deque()
        self._sorted: list[float] = []   # the window's numbers, sorted; a NaN (no order) is only counted
        self._nans = 0
        self.maxlen = maxlen

    def append(self, x: float) -> None:
        x = float(x)
        if len(self._window) == self.maxlen:
            old = self._window.popleft()
            if math.isnan(old):
                self._nans -= 1
            else:
                del self._sorted[bisect.bisect_left(self._sorted, old)]
        self._window.append(x)
        if math.isnan(x):
            self._nans += 1
        else:
            bisect.insort(self._sorted, x)

    def __len__(self) -> int:
        return len(self._window)

    def __iter__(self):
        return iter(self._window)

    def median(self) -> float:
        """nan when empty or when a sample is NaN (as np.median)."""
        xs, n = self._sorted, len(self._sorted)
        if n == 0 or self._nans:
            return math.nan
        # np.median is np.mean of the middle one or two, a sum that starts at +0.0: a zero median is +0.0
        return 0.0 + xs[n // 2] if n % 2 else ((0.0 + xs[n // 2 - 1]) + xs[n // 2]) / 2.0


class TrafficEstimate:
    """The samples of one tick stream (a new stream gets a new estimate); ``observe`` once per tick. Only the latest MAX_SAMPLES of each kind are kept,
    so a stack that never starts a new episode has a bounded estimate that follows its traffic."""

    def __init__(self) -> None:
        self.speeds = WindowMedian(MAX_SAMPLES)
        self.headways = WindowMedian(MAX_SAMPLES)
        self.residuals = WindowMedian(MAX_SAMPLES)
        self._last: tuple[float, dict] = (math.nan, {})   # the previous state's time and cars by id

    def observe(self, snap: WorldSnapshot) -> None:
        """The speeds of the cars seen, the headways of consecutive ones and the track residual of each car seen on
        the previous state too (at most MAX_TRACK_DT before). A car with a non-finite position, speed or
        acceleration is skipped (the nodes' input guard drops such states; an in-process caller may not), and only
        positive headways count (two cars at one s are no measure of a gap)."""
        seen = [c for c in snap.others if math.isfinite(c.s) and math.isfinite(c.speed) and math.isfinite(c.accel)
                and c.speed >= 0.0]
        cars = sorted(((c.s, c.speed) for c in seen), key=lambda c: c[0])
        for i, (s, v) in enumerate(cars):
            self.speeds.append(v)
            if i + 1 < len(cars) and v >= MIN_SPEED_FOR_HEADWAY and cars[i + 1][0] > s:
                self.headways.append((cars[i + 1][0] - s) / v)
        t_last, last = self._last
        dt = snap.time - t_last
        if 0.0 < dt <= MAX_TRACK_DT:
            for c in seen:
                if c.id in last:
                    self.residuals.append(abs(c.s - predicted_s(*last[c.id], dt)))
        self._last = (snap.time, {c.id: (c.s, c.speed, c.accel) for c in seen})

    @property
    def speed(self) -> float:
        """m/s, the median highway speed seen (nan before any car)."""
        return self.speeds.median()

    @property
    def headway(self) -> float:
        """s, the median front-to-front time headway seen (nan before any pair of cars)."""
        return self.headways.median()

    @property
    def track_residual(self) -> float:
        """m, the median track residual (nan before any car was seen twice)."""
        return self.residuals.median()


MAX_TRACK_DT = 1.0   # s: a car's state older than this predicts nothing worth comparing


def predicted_s(s: float, v: float, a: float, dt: float) -> float:
    """Where a car at s with speed v and acceleration a is after dt, if it keeps a (and stops at v = 0)."""
    if a < 0.0 and v + a * dt < 0.0:
        return s - v * v / (2.0 * a)
    return s + v * dt + 0.5 * a * dt * dt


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
    """The name of the catalog's policy whose training traffic fits the estimate best, or None (no policy fits, too
    few headways seen, no track yet, or tracks too inconsistent for observations as exact as the policies were
    trained on). Ties go to the first name in sorted order, so the choice never depends on dict order."""
    if len(estimate.headways) < params.min_headways:
        return None
    if not estimate.residuals or estimate.track_residual > params.max_track_residual:
        return None
    speed, headway = estimate.speed, estimate.headway
    best, best_d = None, math.inf
    for name in sorted(catalog):
        d = fit_distance(speed, headway, catalog[name], params)
        if d < best_d:
            best, best_d = name, d
    return best


NO_POLICY_REASON = "rl_unavailable"   # the reason of a policy node's plan when no policy fits (not a real plan)


class PolicySwitch:
    """The switch of one agent: the catalog of policies' training traffic, and the estimate of the traffic seen.

    ``observe`` takes each world state the agent acts on and returns the chosen name (or None). In one process (one
    stream of ticks) the estimate is the episode's: a new episode id starts a new one. A node follows several
    streams at once (the bridge's and any other writer's; merge_world.guard.TickSequence) and passes each stream's
    own estimate (``estimate=``, kept in the stream's state: ros_io.WorldInput.stream_state), so a writer beside
    the bridge cannot poison, freeze, reset or evict the bridge's: it moves only its own stream's choice."""

    def __init__(self, catalog: dict[str, TrafficSignature], params: SwitchParams = SwitchParams()):
        check(len(catalog) > 0, "the traffic switch needs at least one policy")
        self.catalog, self.params = dict(catalog), params
        self.reset()

    def reset(self) -> None:
        self.episode: int | None = None
        self.own = TrafficEstimate()          # the episode's, when no stream's estimate is passed
        self.estimate = TrafficEstimate()     # the one observed last (for a reason text)

    def observe(self, snap: WorldSnapshot, estimate: TrafficEstimate | None = None) -> str | None:
        if estimate is None:
            if snap.episode_id != self.episode:
                self.episode, self.own = snap.episode_id, TrafficEstimate()
            estimate = self.own
        estimate.observe(snap)
        self.estimate = estimate
        return choose_policy(estimate, self.catalog, self.params)
