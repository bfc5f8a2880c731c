"""ROS-free world snapshot: what the bridge publishes each tick and what every planner consumes.

Frames and units
- x, y: SUMO network frame (m), front-bumper centre. The highway runs along +x; the merge node is at (0, 0).
- s: path coordinate of the front bumper along the ego's route (ramp, junction, highway), 0 at the ego's start.
  Highway cars are projected onto the same coordinate: past the merge point the ego's route *is* the highway.
- A highway car occupies [s - length, s]; only the part beyond ``merge_s`` lies on the ego's route.
"""
from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from numba import njit


@dataclass(frozen=True)
class VehicleState:
    id: str
    x: float          # m
    y: float          # m
    s: float          # m, front bumper along the ego's route
    speed: float      # m/s
    accel: float      # m/s^2
    length: float = 5.0  # m

    @classmethod
    def of_floats(cls, id: str, x: float, y: float, s: float, speed: float, accel: float,
                  length: float) -> "VehicleState":
        """The same as the constructor for arguments of the right types, 2.5x faster: a frozen dataclass's
        __init__ sets each field through object.__setattr__. For f-hat rollouts, which build ~75 a decision."""
        v = object.__new__(cls)
        d = v.__dict__
        d["id"], d["x"], d["y"], d["s"], d["speed"], d["accel"], d["length"] = id, x, y, s, speed, accel, length
        return v

    def moved(self, ds: float, speed: float, accel: float, path: "EgoPath | None" = None) -> "VehicleState":
        """The same vehicle advanced by ds along its lane (x shifts with s on the straight highway)."""
        s = self.s + ds
        if path is not None:
            x, y = path.xy(s)
        else:
            x, y = self.x + ds, self.y
        return VehicleState.of_floats(self.id, float(x), float(y), float(s), float(speed), float(accel), self.length)


@dataclass(frozen=True)
class EgoPath:
    """Polyline of the ego's route: maps path coordinate s to (x, y)."""
    s_points: np.ndarray  # (n,) increasing
    x_points: np.ndarray  # (n,)
    y_points: np.ndarray  # (n,)

    def __post_init__(self) -> None:
        shape = None
        for name in ("s_points", "x_points", "y_points"):
            try:
                arr = np.asarray(getattr(self, name), dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"path field {name!r} is not a numeric array: {exc}") from None
            if arr.ndim != 1 or arr.size == 0:
                raise ValueError(f"path field {name!r} must be a non-empty 1-D array, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"path field {name!r} contains non-finite values")
            if shape is not None and arr.shape != shape:
                raise ValueError(f"path field {name!r} has shape {arr.shape}, expected {shape}")
            shape = arr.shape
            if name == "s_points" and arr.size > 1 and np.any(np.diff(arr) <= 0):
                raise ValueError("path field 's_points' must be strictly increasing")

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
    path: EgoPath | None = None  # ego route geometry: not in WorldState, it comes once per route (EgoRoute message)
    conflict_s: float = 0.0     # m, where the conflict area starts (the junction's entry, <= merge_s); 0: not known

    @classmethod
    def of_fields(cls, *, time, tick, episode_id, merge_s, goal_s, ego, others, dt, sensor_range, path,
                  conflict_s) -> "WorldSnapshot":
        """The constructor without its per-field object.__setattr__ (every field given, of the right types): for
        f-hat rollouts, which build five a decision."""
        w = object.__new__(cls)
        w.__dict__.update(time=time, tick=tick, episode_id=episode_id, merge_s=merge_s, goal_s=goal_s, ego=ego,
                          others=others, dt=dt, sensor_range=sensor_range, path=path, conflict_s=conflict_s)
        return w

    @property
    def conflict_start(self) -> float:
        """Where the ego starts to occupy the highway's conflict area: conflict_s, or merge_s when not known."""
        return self.conflict_s if 0.0 < self.conflict_s <= self.merge_s else self.merge_s

    def on_path(self, v: VehicleState) -> bool:
        """True once any part of a highway car is past the merge point (it then blocks the ego's route)."""
        return v.s > self.merge_s

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(s, speed, accel, length) of the other vehicles as float64 arrays, in ``others`` order (copies)."""
        s, v, a, length, _, _ = car_columns(self)
        return s.copy(), v.copy(), a.copy(), length.copy()

    def __getattr__(self, name: str):
        # reached only for an attribute not in __dict__: a predicted state's ``others``, built on first use
        if name == "others" and _LAZY in self.__dict__:
            others = _vehicles(*self.__dict__.pop(_LAZY))
            self.__dict__["others"] = others
            return others
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


# A snapshot's __dict__ is not its field map (use dataclasses.replace / fields): besides the fields it holds
_CARS = "_cars"          # the car columns, cached (the snapshot is frozen; the arrays are read-only)
_LAZY = "_lazy_others"   # a predicted state's (ids, order, columns) from which ``others`` is built on first use


def car_columns(snap: WorldSnapshot) -> tuple[np.ndarray, ...]:
    """(s, speed, accel, length, x, y) of ``snap.others`` as C-contiguous float64 arrays, in that order: built once
    per snapshot, for the compiled checks and the observation (read them, never write them)."""
    cols = snap.__dict__.get(_CARS)
    if cols is None:
        cols = _keep_columns(snap, np.array(_rows(snap.others), dtype=np.float64).reshape(-1, 6))
    return cols


def _rows(vehicles) -> list[tuple]:
    """Each vehicle's (s, speed, accel, length, x, y): the car columns' order."""
    return [(v.s, v.speed, v.accel, v.length, v.x, v.y) for v in vehicles]


def _keep_columns(snap: WorldSnapshot, rows: np.ndarray) -> tuple[np.ndarray, ...]:
    """Cache the cars' (n, 6) rows as car_columns' read-only columns: rows of one transposed copy."""
    t = np.array(rows.T, order="C")   # a copy, whatever the rows' layout: the columns share nothing writable
    t.flags.writeable = False
    cols = tuple(t)
    snap.__dict__[_CARS] = cols
    return cols


def predicted_snapshot(fields: dict, ids: list, order: np.ndarray, columns: tuple) -> WorldSnapshot:
    """A snapshot of f-hat's whose cars are given as read-only columns (s, speed, accel, length, x, y), sorted by s,
    and ``order``: each row's index into ``ids``. Its ``others`` (VehicleStates) is built only when read: the
    rollout's checks, the observation and the planner read the columns."""
    w = object.__new__(WorldSnapshot)
    w.__dict__.update(fields)
    w.__dict__[_CARS] = columns
    w.__dict__[_LAZY] = (ids, order, columns)
    return w


def _vehicles(ids: list, order: np.ndarray, columns: tuple) -> tuple[VehicleState, ...]:
    s, v, a, length, x, y = (c.tolist() for c in columns)
    of_floats = VehicleState.of_floats
    return tuple([of_floats(ids[c], x[r], y[r], s[r], v[r], a[r], length[r]) for r, c in enumerate(order.tolist())])


def in_sensor_range(x: float, y: float, ego_x: float, ego_y: float, sensor_range: float) -> bool:
    """The bridge's sensing rule: a car is seen when its front is within sensor_range (Euclidean) of the ego's."""
    return (x - ego_x) ** 2 + (y - ego_y) ** 2 <= sensor_range ** 2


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


def min_centre_clearance(snap: WorldSnapshot) -> float:
    """Algorithm 1's distance of a state: the smallest centre-to-centre distance along the route between the ego and
    a car on it, i.e. min of (bumper gap + (L_ego + L_car) / 2); inf when no car is on the route."""
    s, _, _, length, _, _ = car_columns(snap)
    e = snap.ego
    return float(centre_clearance(s.reshape(-1, 1), length, np.array([float(e.s)]), float(e.length),
                                  float(snap.merge_s)))


@njit(cache=True)
def centre_clearance(S, L, s_e, e_len, merge_s):
    """min over cars m and times i of the centre distance (route_gap + (L_ego + L_car) / 2) between the ego front
    s_e[i] and car front S[m, i] (S: (cars, times)); inf for a car not yet past the merge point."""
    best = math.inf
    for m in range(S.shape[0]):
        half = 0.5 * (e_len + L[m])
        for i in range(S.shape[1]):
            f = S[m, i]
            if not f > merge_s:
                continue
            rear = max(f - L[m], merge_s)
            e = s_e[i]
            if rear >= e:
                gap = rear - e
            elif f <= e - e_len:
                gap = (e - e_len) - f
            else:
                gap = -min(f - (e - e_len), e - rear)
            c = gap + half
            if c < best:
                best = c
    return best


def is_unsafe(snap: WorldSnapshot, d_min: float) -> bool:
    """Algorithm 1's IsUnsafe(d_min, x): some car on the ego's route is closer than d_min, centre to centre."""
    return min_centre_clearance(snap) < d_min


_VEHICLE_FIELDS = ("x", "y", "s", "speed", "accel", "length")


def _check_number(val, what: str) -> float:
    if isinstance(val, bool) or not isinstance(val, numbers.Real):
        raise ValueError(f"{what} must be a real number, got {val!r}")
    try:
        f = float(val)
    except OverflowError:   # an int past the float range
        f = math.inf
    if not math.isfinite(f):
        raise ValueError(f"{what} is not finite: {val!r}")
    return f


def _check_vehicle(v, role: str) -> None:
    if not isinstance(v, VehicleState):
        raise ValueError(f"{role} must be a VehicleState, got {type(v).__name__}")
    for name in _VEHICLE_FIELDS:
        _check_number(getattr(v, name), f"world state: field {name!r} of vehicle {v.id!r} ({role})")
    if v.speed < 0:
        raise ValueError(f"world state: field 'speed' of vehicle {v.id!r} ({role}) is negative: {v.speed!r}")
    if v.length <= 0:
        raise ValueError(f"world state: field 'length' of vehicle {v.id!r} ({role}) must be > 0: {v.length!r}")


# the value types the vectorised check takes (what the bridge and the messages give): numpy converts them as float()
# does; any other (an int, a numpy string, an object with __float__, a one-element array, a bool) gets the
# per-vehicle checks, which name what is wrong
_PLAIN_NUMBERS = frozenset({float, np.float64})
_VALID = "_validated"   # set in a snapshot's __dict__ once validate_snapshot passed it (the snapshot is frozen)


def is_validated(snap: WorldSnapshot) -> bool:
    return bool(snap.__dict__.get(_VALID))


def mark_valid(snap: WorldSnapshot) -> WorldSnapshot:
    """For code that builds a snapshot from a validated one by arithmetic that keeps it valid (f-hat's rollout):
    the planners then skip re-checking it. Never for a snapshot built from outside input."""
    snap.__dict__[_VALID] = True
    return snap


def validate_snapshot(snap: WorldSnapshot) -> None:
    """Raise ValueError naming the field and vehicle when a snapshot cannot be planned on (NaN/inf, negative speed,
    non-positive length, duplicate ids, bad types). Vectorised: the per-vehicle checks run only to name a failure.
    A snapshot that passed once is not checked again (it is frozen)."""
    if not isinstance(snap, WorldSnapshot):
        raise ValueError(f"snapshot must be a WorldSnapshot, got {type(snap).__name__}")
    if is_validated(snap):
        return
    for name in ("time", "merge_s", "goal_s", "dt", "sensor_range", "conflict_s"):
        _check_number(getattr(snap, name), f"world state: field {name!r}")
    if snap.conflict_s != 0 and snap.conflict_s > snap.merge_s:   # 0: not known (the message's convention)
        raise ValueError(f"world state: field 'conflict_s' ({snap.conflict_s!r}) is past merge_s ({snap.merge_s!r})")
    if snap.dt <= 0:
        raise ValueError(f"world state: field 'dt' must be > 0, got {snap.dt!r}")
    if not isinstance(snap.others, tuple):
        raise ValueError(f"world state: field 'others' must be a tuple, got {type(snap.others).__name__}")
    if snap.path is not None and not isinstance(snap.path, EgoPath):
        raise ValueError(f"world state: field 'path' must be an EgoPath or None, got {type(snap.path).__name__}")
    vehicles = (snap.ego,) + snap.others
    ok = all(isinstance(v, VehicleState) for v in vehicles)
    if ok:
        rows = _rows(vehicles)
        ok = _PLAIN_NUMBERS.issuperset(map(type, itertools.chain.from_iterable(rows)))
    if ok:
        arr = np.array(rows, dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            # a finite sum: every value finite (a sum past 1e308 only sends it to the per-vehicle checks)
            ok = bool(np.isfinite(arr.sum()) and arr[:, 1].min() >= 0 and arr[:, 3].min() > 0)
    if not ok:
        _check_vehicle(snap.ego, "ego")
        for v in snap.others:
            _check_vehicle(v, "other")
    ids = [v.id for v in vehicles]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ValueError(f"world state: duplicate vehicle id {dup!r}")
    if ok and _CARS not in snap.__dict__:   # the rows just checked are the car columns the compiled checks read
        _keep_columns(snap, arr[1:])
    mark_valid(snap)
