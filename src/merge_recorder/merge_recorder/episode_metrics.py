"""Episode outcome and metrics recomputed from recorded world states (scripts/recording_metrics.py).

What the recording holds: the bridge publishes the world state of ticks 0 .. N-1 of an episode and then, instead of
the state of tick N (the one in which the episode ended), the EpisodeResult. So the last step is never seen and
is reconstructed:

- the ego: the bridge's own kinematics, ``ego_step`` from the last state (s, v, a) under the jerk applied for tick
  N-1: the first finite recorded /merge/jerk_command for (episode, N-1) if there is one, else the bridge's fallback
  (brake towards -fallback_decel or hold, from the recorded bridge parameters). That gives s_N, a_N and the last
  applied jerk exactly.
- the other cars: constant acceleration over the tick with SUMO's Euler update (v' = max(v + a dt, 0), s' = s + v' dt).

Outcome (in the simulation's order): crashed if a car on the ego's route is predicted to overlap the ego at tick N
(route_gap < 0); else merged if s_N >= goal_s; else timed out if N dt >= time_limit; else "unknown".
Metrics: ticks = N; time to merge = N dt; mean |jerk| = (sum_{k=1..N-1} |a_k - a_{k-1}| / dt + |j_N|) / N (jerk from
the ego's acceleration differences, a_0 = 0); closest gap = min route_gap over ticks 0..N-1 and the predicted tick
N (not after a crash); highway braking = max -accel over the same (a lower bound: tick N's accelerations are not
published), and the braking imposed on the cars behind the ego (merge_world.imposed_braking, the recorded
scenario's thresholds) over ticks 0..N-1 (lower bounds too); initial speed = ego speed at tick 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from merge_world.imposed_braking import ImposedBraking, ImposedBrakingRule
from merge_world.kinematics import EgoLimits, braking_jerk, ego_step
from merge_world.vehicle import VehicleModel
from merge_world.world import route_gap

OUTCOMES = {1: "merged", 2: "crashed", 3: "timed_out"}


@dataclass
class Recomputed:
    episode_id: int
    ticks: int = 0
    outcome: str = "unknown"
    time_to_merge: float = math.nan
    mean_abs_jerk: float = math.nan
    min_gap: float = math.inf
    max_highway_brake: float = 0.0
    imposed: ImposedBraking = field(default_factory=ImposedBraking)   # over ticks 0..N-1: a lower bound
    initial_speed: float = math.nan
    final_jerk_source: str = ""       # "command" | "fallback"
    notes: list[str] = field(default_factory=list)
    complete: bool = True             # ticks 0..N-1 all present


@dataclass(frozen=True)
class Tolerances:
    time: float = 1e-6       # s
    jerk: float = 1e-6       # m/s^3
    gap: float = 0.05        # m (tick N's gap comes from a constant-acceleration prediction of the other cars)
    speed: float = 1e-9      # m/s
    brake: float = 1e-6      # m/s^2 (recomputed must not exceed the recorded: it is a lower bound)


@dataclass(frozen=True)
class RecordedSettings:
    """What the recomputation needs besides the messages, as the recording's run had it."""
    vehicle: VehicleModel      # the ego's limits (and f-hat's parameters)
    time_limit: float          # s, the episode's time limit
    fallback: str = "brake"    # the bridge's fallback: "brake" or "hold"
    fallback_decel: float = 2.0  # m/s^2
    imposed_braking: ImposedBrakingRule = field(default_factory=ImposedBrakingRule)


def recorded_settings(metadata: dict[str, dict[str, str]]) -> RecordedSettings:
    """The settings from a recording's metadata: the configuration files as they were when recorded, else today's
    installed ones; recordings made before 2026-12-17 (the vehicle model) kept the ego's limits in
    config/scenario.yaml's ego section. ConfigError when no usable time limit is found."""
    import json

    from merge_world.config import ConfigError, from_dict, load_yaml, parse_yaml, share_file
    from merge_world.vehicle import load_vehicle_model
    files = metadata.get("config_files", {})
    scen_text = files.get("package://sumo_bridge/config/scenario.yaml") or files.get("config/scenario.yaml")
    vehicle_text = files.get("package://merge_world/config/vehicle_model.yaml")
    scen_data = parse_yaml(scen_text) if scen_text else None
    old_limits = {k: scen_data["ego"].pop(k) for k in ("speed_max", "accel_min", "accel_max", "jerk_min", "jerk_max")
                  if scen_data and k in scen_data.get("ego", {})}
    try:   # the episode's time limit, the one figure of the scenario that the metrics need
        time_limit = float((scen_data or load_yaml(share_file("sumo_bridge", "config/scenario.yaml")))["time_limit"])
    except (ConfigError, KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"no usable time_limit in the recorded or installed scenario file ({exc!r})") from exc
    vehicle = from_dict(VehicleModel, parse_yaml(vehicle_text), "vehicle_model") if vehicle_text else \
        VehicleModel(limits=from_dict(EgoLimits, old_limits, "scenario.ego")) if old_limits else load_vehicle_model()
    bp = {k: json.loads(v) for k, v in metadata.get("bridge_parameters", {}).items() if k != "node"}
    imposed = (scen_data or {}).get("imposed_braking")   # recordings made before 2026-12-18 had none: the defaults
    rule = from_dict(ImposedBrakingRule, imposed, "scenario.imposed_braking") if imposed else ImposedBrakingRule()
    return RecordedSettings(vehicle, time_limit, bp.get("fallback", "brake"), float(bp.get("fallback_decel", 2.0)),
                            rule)


def recompute(states: list, commands: list, limits: EgoLimits, time_limit: float, fallback: str = "brake",
              fallback_decel: float = 2.0, imposed_rule: ImposedBrakingRule | None = None) -> Recomputed:
    """One episode from its world states (merge_interfaces/WorldState, any order) and the recorded commands."""
    by_tick = {}
    for s in states:
        by_tick.setdefault(int(s.tick), s)
    ticks = sorted(by_tick)
    st = [by_tick[k] for k in ticks]
    r = Recomputed(episode_id=int(st[0].episode_id), imposed=ImposedBraking(imposed_rule or ImposedBrakingRule()))
    missing = sorted(set(range(ticks[-1] + 1)) - set(ticks))
    if missing:
        r.complete = False
        r.notes.append(f"{len(missing)} tick(s) not recorded (first {missing[0]})")
    dt = float(st[-1].dt)
    last = st[-1]
    n = ticks[-1] + 1
    r.ticks = n
    if ticks[0] == 0:
        r.initial_speed = float(st[0].ego.speed)
    # jerk applied on the published steps, from acceleration differences (a_0 = 0 at reset)
    total = 0.0
    for prev, cur in zip(st, st[1:]):
        if cur.tick == prev.tick + 1:
            total += abs(cur.ego.accel - prev.ego.accel) / dt
    # the unseen last step
    e = last.ego
    jerk = None
    for c in commands:
        if int(c.episode_id) == r.episode_id and int(c.tick) == last.tick and math.isfinite(c.jerk):
            jerk = float(c.jerk)
            r.final_jerk_source = "command"
            break
    if jerk is None:
        jerk = 0.0 if fallback == "hold" else braking_jerk(e.accel, fallback_decel, dt, limits)
        r.final_jerk_source = "fallback"
    s1, v1, a1, j1 = ego_step(e.s, e.speed, e.accel, jerk, dt, limits)
    total += abs(j1)
    r.mean_abs_jerk = total / n
    predicted = []
    for c in last.vehicles:
        v = max(c.speed + c.accel * dt, 0.0)
        predicted.append((c.s + v * dt, c.length, c.accel))
    crash = any(route_gap(s1, e.length, cs, cl, last.merge_s) < 0 for cs, cl, _ in predicted)
    for snap in st:
        r.imposed.update(snap.ego.s, snap.merge_s, snap.vehicles)
        for c in snap.vehicles:
            r.max_highway_brake = max(r.max_highway_brake, -c.accel)
            r.min_gap = min(r.min_gap, route_gap(snap.ego.s, snap.ego.length, c.s, c.length, snap.merge_s))
    if crash:
        r.outcome = "crashed"
    else:
        for cs, cl, ca in predicted:
            r.min_gap = min(r.min_gap, route_gap(s1, e.length, cs, cl, last.merge_s))
        if s1 >= last.goal_s:
            r.outcome = "merged"
            r.time_to_merge = round(n * dt, 9)
        elif n * dt >= time_limit - 1e-9:
            r.outcome = "timed_out"
        else:
            r.outcome = "unknown"
            r.notes.append("the last recorded state is neither merged, crashed nor timed out on the next tick")
    return r


def close(a: float, b: float, tol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= tol


def compare(res, r: Recomputed, tol: Tolerances = Tolerances()) -> list[str]:
    """Mismatches between a recorded EpisodeResult and the recomputation, as 'field: recorded X, recomputed Y'."""
    out = []
    rec_outcome = OUTCOMES.get(int(res.outcome), f"code {res.outcome}")
    if rec_outcome != r.outcome:
        out.append(f"outcome: recorded {rec_outcome}, recomputed {r.outcome}")
    if int(res.ticks) != r.ticks:
        out.append(f"ticks: recorded {res.ticks}, recomputed {r.ticks}")
    for name, t in (("time_to_merge", tol.time), ("mean_abs_jerk", tol.jerk), ("min_gap", tol.gap),
                    ("initial_speed", tol.speed)):
        a, b = float(getattr(res, name)), float(getattr(r, name))
        if not close(a, b, t):
            out.append(f"{name}: recorded {a!r}, recomputed {b!r} (tolerance {t})")
    if r.max_highway_brake > float(res.max_highway_brake) + tol.brake:
        out.append(f"max_highway_brake: recomputed {r.max_highway_brake!r} exceeds the recorded "
                   f"{float(res.max_highway_brake)!r} (it is a lower bound)")
    # imposed braking: also lower bounds (tick N's accelerations are not published)
    if r.imposed.imposed_max_brake > float(res.imposed_max_brake) + tol.brake:
        out.append(f"imposed_max_brake: recomputed {r.imposed.imposed_max_brake!r} exceeds the recorded "
                   f"{float(res.imposed_max_brake)!r} (it is a lower bound)")
    if r.imposed.hard_braking_cars > int(res.hard_braking_cars):
        out.append(f"hard_braking_cars: recomputed {r.imposed.hard_braking_cars} exceeds the recorded "
                   f"{res.hard_braking_cars} (it is a lower bound)")
    for name in ("imposed_at_limit", "follower_standstill"):
        if getattr(r.imposed, name) and not getattr(res, name):
            out.append(f"{name}: recomputed true, recorded false")
    return out
