"""The merge episode in SUMO through libsumo: reset(traffic, seed) -> snapshot; step(jerk) -> snapshot, outcome.

libsumo runs ONE simulation per process, so a process holds at most one live :class:`MergeSimulation`; a newer
instance takes the simulation over and the older one refuses further use. A reset reloads the network
(``simulation.load``, a few ms) so that no state leaks from one episode into the next: the same seed gives the same
traffic and, for the same commands, the same outcome, whatever ran before.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from merge_world.config import ConfigError
from merge_world.imposed_braking import ImposedBraking
from merge_world.kinematics import ego_step
from merge_world.vehicle import VehicleModel, load_vehicle_model
from .network import build_network, sumo_home
from .scenario import ScenarioParams, TrafficModel, load_scenario, load_traffic_models, traffic_model
from .sensor import Sensor, SensorModel, sensor_model
from .geometry import RouteGeometry, route_geometry
from merge_world.world import VehicleState, WorldSnapshot, in_sensor_range, route_gap

EGO = "ego"
_ROUTES = {"r_hw": ("hw_in", "hw_out"), "r_out": ("hw_out",), "r_ego": ("ramp", "hw_out")}
from .geometry import HW_JUNCTION_LANE as _HW_JUNCTION


class Outcome(IntEnum):
    RUNNING = 0
    MERGED = 1
    CRASHED = 2
    TIMED_OUT = 3


@dataclass
class EpisodeMetrics:
    episode_id: int
    traffic_model: str
    seed: int
    initial_speed: float
    outcome: Outcome = Outcome.RUNNING
    ticks: int = 0
    time_to_merge: float = math.nan   # s, only when merged
    sum_abs_jerk: float = 0.0
    min_gap: float = math.inf          # m, bumper gap to a car on the ego's route
    max_highway_brake: float = 0.0     # m/s^2, strongest highway-car deceleration (positive number)
    fallback_commands: int = 0
    rejected_commands: int = 0
    degraded_commands: int = 0         # applied commands whose source was "fallback" (a planner missing)
    imposed: ImposedBraking = field(default_factory=ImposedBraking)   # what the merge imposes on the cars behind

    @property
    def mean_abs_jerk(self) -> float:
        return self.sum_abs_jerk / self.ticks if self.ticks else 0.0

    @property
    def degraded(self) -> bool:
        """Any bridge fallback or degraded (planner-missing) command in the episode."""
        return self.fallback_commands > 0 or self.degraded_commands > 0

    def as_dict(self) -> dict:
        return {"episode_id": self.episode_id, "traffic_model": self.traffic_model, "seed": self.seed,
                "outcome": self.outcome.name.lower(), "ticks": self.ticks, "time_to_merge": self.time_to_merge,
                "mean_abs_jerk": self.mean_abs_jerk, "min_gap": self.min_gap,
                "max_highway_brake": self.max_highway_brake, "initial_speed": self.initial_speed,
                "fallback_commands": self.fallback_commands, "rejected_commands": self.rejected_commands,
                "degraded_commands": self.degraded_commands, "degraded": self.degraded, **self.imposed.as_dict()}


@dataclass(frozen=True)
class StepResult:
    snapshot: WorldSnapshot   # the ground truth (the metrics and the outcome are computed on it)
    outcome: Outcome
    applied_jerk: float  # m/s^3 after clipping to the jerk, acceleration and speed limits
    observation: WorldSnapshot | None = None   # what the sensor model shows the agent (sensor.py); the truth when
                                               # the sensing is perfect

    @property
    def done(self) -> bool:
        return self.outcome != Outcome.RUNNING


_ACTIVE: "MergeSimulation | None" = None


_ROAD_SPEED_LIMIT = 30.0      # m/s, every edge of the network (network/merge.edg.xml)
# the SUMO vehicle type a highway car's type starts from, by car-following model: the default type is SUMO's Krauss;
# the IDM's is defined, with the driver's IDM parameters, in an additional file (_driver_type_args)
_HW_BASE_TYPE = {"krauss": "DEFAULT_VEHTYPE", "idm": "hw_idm"}


def _driver_type_args(driver) -> list[str]:
    """SUMO options that define the highway cars' base type when SUMO's default (Krauss) is not it: an additional
    file with the IDM type and its parameters (written once per parameter set, in the network's cache folder)."""
    if driver.model == "krauss":
        return []
    import hashlib
    from .network import cache_dir
    xml = (f'<additional>\n  <vType id="{_HW_BASE_TYPE[driver.model]}" carFollowModel="IDM" '
           f'delta="{driver.delta!r}" stepping="{driver.stepping!r}"/>\n</additional>\n')
    out = cache_dir() / f"hw-{driver.model}-{hashlib.sha256(xml.encode()).hexdigest()[:16]}.add.xml"
    if not out.is_file():
        tmp = out.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(xml)
        tmp.replace(out)     # atomic: parallel workers never read a half-written file
    return ["--additional-files", str(out)]


class MergeSimulation:
    def __init__(self, scenario: ScenarioParams | None = None, traffic_models: dict[str, TrafficModel] | None = None,
                 vehicle: VehicleModel | None = None, sensor: SensorModel | str | None = None):
        """``sensor``: what the agent is shown (a SensorModel or its name in config/sensor_models.yaml; default
        $MERGE_SENSOR_MODEL, else perfect)."""
        self.params = scenario or load_scenario()
        self.sensor = Sensor(sensor_model(sensor))
        self.models = traffic_models if traffic_models is not None else load_traffic_models()
        self.vehicle = vehicle or load_vehicle_model()
        self.limits = self.vehicle.limits
        if self.params.ego.start_speed_max > self.limits.speed_max:
            raise ConfigError(f"scenario.ego.start_speed_max ({self.params.ego.start_speed_max}) exceeds the vehicle "
                              f"model's speed_max ({self.limits.speed_max})")
        self.net_file = build_network()
        self._sumo_args = ["sumo", "-n", str(self.net_file), "--step-length", repr(self.params.tick),
                           "--collision.action", "remove", "--collision.check-junctions", "true",
                           "--collision.mingap-factor", "0", "--time-to-teleport", "-1", "--no-step-log", "true",
                           "--no-warnings", "true", "--insertion-checks", "none", "--eager-insert", "true",
                           "--duration-log.disable", "true"]
        self._episode_id = 0
        self._started = False
        self.geometry: RouteGeometry | None = None
        self.metrics: EpisodeMetrics | None = None
        self.snapshot: WorldSnapshot | None = None      # the ground truth
        self.observation: WorldSnapshot | None = None   # what the sensor shows of it
        self._outcome = Outcome.RUNNING

    # ------------------------------------------------------------------ lifecycle
    def _libsumo(self):
        global _ACTIVE
        os.environ.setdefault("SUMO_HOME", str(sumo_home()))
        import libsumo
        if _ACTIVE is not self:
            if _ACTIVE is not None:
                _ACTIVE._started = False
            _ACTIVE = self
            self._started = False
        return libsumo

    def close(self) -> None:
        global _ACTIVE
        if _ACTIVE is self and self._started:
            import libsumo
            libsumo.close()
            _ACTIVE = None
        self._started = False

    def route(self) -> RouteGeometry:
        """The ego's route (the same for every episode: one network), read from the network file with sumolib."""
        if self.geometry is None:
            self.geometry = route_geometry(self.net_file, self.params)
        return self.geometry

    # ------------------------------------------------------------------ episode
    def reset(self, traffic: str | TrafficModel, seed: int, episode_id: int | None = None) -> WorldSnapshot:
        model = traffic if isinstance(traffic, TrafficModel) else traffic_model(traffic, self.models)
        if not (isinstance(seed, (int, np.integer)) and 0 <= int(seed) < 2**63):
            raise ValueError(f"seed must be an integer in [0, 2^63), got {seed!r}")
        self._check_driver(model)
        ls = self._libsumo()
        args = self._sumo_args + ["--seed", str(int(seed) % 2**31)] + _driver_type_args(model.driver)
        if self._started:
            ls.simulation.load(args[1:])
        else:
            ls.start(args)
            self._started = True
        self.route()
        self._episode_id = self._episode_id + 1 if episode_id is None else int(episode_id)
        # children 0 and 1 are what they were before the drivers' (child 2) and the sensor's (child 3) existed
        ego_rng, traffic_rng, self._driver_rng, sensor_rng = (np.random.default_rng(s)
                                                              for s in np.random.SeedSequence(int(seed)).spawn(4))
        self.sensor.reset(sensor_rng)
        e = self.params.ego
        v0 = float(ego_rng.uniform(e.start_speed_min, e.start_speed_max))

        for rid, edges in _ROUTES.items():
            ls.route.add(rid, list(edges))
        self._define_types(ls, model)
        self._model = model
        self._traffic_rng = traffic_rng
        self._dt = self.params.tick
        self._platoon_x = self._initial_platoon(model, traffic_rng)
        # Step A: insert the highway cars one tick *before* their episode-start positions; step B moves them there
        # and inserts the ego at the ramp start. Cars inside the junction cannot depart there, so they depart on
        # the highway and are moved onto the junction lane before step B.
        g = self.geometry
        self._car_count = 0
        junction_cars = []
        for x in self._platoon_x:
            x_a = x - model.speed * self._dt
            vid = self._new_car_id()
            if x_a >= g.hw_out_x0:
                self._add_car(ls, vid, "r_out", repr(x_a - g.hw_out_x0))
            elif x_a <= g.hw_in_x1:
                self._add_car(ls, vid, "r_hw", repr(x_a - g.hw_in_x0))
            else:
                self._add_car(ls, vid, "r_hw", "0")
                junction_cars.append((vid, x_a - g.hw_in_x1))
        # the upstream stream: the next car's front crosses the highway's start at entry time t_k (episode time)
        self._next_entry = self._first_entry_time(model, traffic_rng)
        ls.simulationStep()
        for vid, pos in junction_cars:
            ls.vehicle.moveTo(vid, _HW_JUNCTION, pos)
        ls.vehicle.add(EGO, "r_ego", typeID="ego", depart="now", departPos="0", departSpeed=repr(v0),
                       departLane="0")
        self._insert_entering_cars(ls, episode_time=0.0)
        ls.simulationStep()
        if EGO not in ls.vehicle.getIDList():
            raise RuntimeError("the ego was not inserted")
        ls.vehicle.setSpeedMode(EGO, 32)   # the ego follows our speed exactly (no SUMO safety override)
        ls.vehicle.setLaneChangeMode(EGO, 0)
        self._t0 = ls.simulation.getTime()
        self._ego_v, self._ego_a = v0, 0.0
        self._outcome = Outcome.RUNNING
        self.metrics = EpisodeMetrics(self._episode_id, model.name, int(seed), v0,
                                      imposed=ImposedBraking(self.params.imposed_braking))
        self.snapshot = self._snapshot(ls, tick=0)
        self.observation = self.sensor.observe(self.snapshot)
        self._update_metrics(self.snapshot)
        return self.snapshot

    def step(self, jerk: float) -> StepResult:
        """Apply ``jerk`` (m/s^3) for one tick. Non-finite jerk raises ValueError (the caller chooses a fallback)."""
        if self.snapshot is None or self.metrics is None:
            raise RuntimeError("step() before reset()")
        if self._outcome != Outcome.RUNNING:
            raise RuntimeError(f"episode already ended ({self._outcome.name.lower()}); call reset()")
        if _ACTIVE is not self:
            raise RuntimeError("another MergeSimulation took over this process's libsumo simulation")
        jerk = float(jerk)
        if not math.isfinite(jerk):
            raise ValueError(f"jerk command must be finite, got {jerk!r}")
        import libsumo as ls
        ego = self.snapshot.ego
        _, v1, a1, j_applied = ego_step(ego.s, self._ego_v, self._ego_a, jerk, self._dt, self.limits)
        ls.vehicle.setSpeed(EGO, v1)
        tick = self.snapshot.tick + 1
        self._insert_entering_cars(ls, episode_time=tick * self._dt)
        ls.simulationStep()
        self._ego_v, self._ego_a = v1, a1
        m = self.metrics
        m.ticks = tick
        m.sum_abs_jerk += abs(j_applied)
        crashed = EGO in ls.simulation.getCollidingVehiclesIDList() or EGO not in ls.vehicle.getIDList()
        if crashed:
            self._outcome = Outcome.CRASHED
            # the ego has been removed: report its last commanded state advanced by one tick
            s1 = ego.s + v1 * self._dt
            snap = WorldSnapshot(time=tick * self._dt, tick=tick, episode_id=self._episode_id,
                                 merge_s=self.geometry.merge_s, goal_s=self.geometry.goal_s,
                                 ego=ego.moved(s1 - ego.s, v1, a1, self.geometry.path), others=(),
                                 dt=self._dt, sensor_range=self.params.sensor_range, path=self.geometry.path,
                                 conflict_s=self.geometry.conflict_s)
        else:
            snap = self._snapshot(ls, tick)
            self._update_metrics(snap)
            if snap.ego.s >= self.geometry.goal_s:
                self._outcome = Outcome.MERGED
                m.time_to_merge = snap.time
            elif snap.time >= self.params.time_limit - 1e-9:
                self._outcome = Outcome.TIMED_OUT
        m.outcome = self._outcome
        self.snapshot = snap
        self.observation = self.sensor.observe(snap)
        return StepResult(snap, self._outcome, j_applied, self.observation)

    @property
    def outcome(self) -> Outcome:
        return self._outcome

    # ------------------------------------------------------------------ traffic
    def _initial_platoon(self, model: TrafficModel, rng: np.random.Generator) -> list[float]:
        """Front x of the cars on the highway at episode start: consecutive fronts are headway*speed apart."""
        g = self.geometry
        spacing_lo, spacing_hi = model.headway_min * model.speed, model.headway_max * model.speed
        x = g.hw_out_x1 - self.params.highway_end_margin - rng.uniform(0.0, spacing_hi)
        xs = []
        while x >= g.hw_in_x0 + model.driver.length:
            xs.append(x)
            x -= rng.uniform(spacing_lo, spacing_hi)
        self._upstream_front = x  # where the next car's front is at t=0 (still before the highway's start)
        return xs

    def _first_entry_time(self, model: TrafficModel, rng: np.random.Generator) -> float:
        return (self.geometry.hw_in_x0 - self._upstream_front) / model.speed

    def _insert_entering_cars(self, ls, episode_time: float) -> None:
        """Insert every car whose front has crossed the highway's start by ``episode_time`` (end of this step)."""
        model = self._model
        while self._next_entry <= episode_time + 1e-9:
            pos = model.speed * (episode_time - self._next_entry)
            vid = self._new_car_id()
            self._add_car(ls, vid, "r_hw", repr(pos))
            self._next_entry += self._traffic_rng.uniform(model.headway_min, model.headway_max)

    def _new_car_id(self) -> str:
        self._car_count += 1
        return f"hw{self._car_count:04d}"

    def _check_driver(self, model: TrafficModel) -> None:
        step = model.driver.action_step
        if step and abs(step / self.params.tick - round(step / self.params.tick)) > 1e-9:
            raise ConfigError(f"traffic_models.{model.name}.driver.action_step ({step} s) must be a multiple of the "
                              f"simulation tick ({self.params.tick} s)")

    def _define_types(self, ls, model: TrafficModel) -> None:
        d, e, lim = model.driver, self.params.ego, self.limits
        vt = ls.vehicletype
        for tid, base, length, accel, decel, emerg, vmax in (
                ("hw", _HW_BASE_TYPE[d.model], d.length, d.accel, d.decel, d.emergency_decel, model.speed),
                ("ego", "DEFAULT_VEHTYPE", e.length, lim.accel_max, -lim.accel_min, -lim.accel_min, lim.speed_max)):
            vt.copy(base, tid)
            vt.setLength(tid, length)
            vt.setAccel(tid, accel)
            vt.setDecel(tid, decel)
            vt.setEmergencyDecel(tid, emerg)
            vt.setMaxSpeed(tid, vmax)
            vt.setSpeedFactor(tid, 1.0)
            vt.setSpeedDeviation(tid, 0.0)
        vt.setTau("hw", d.tau)
        vt.setMinGap("hw", d.min_gap)
        if d.model == "krauss":
            vt.setImperfection("hw", d.sigma)
        vt.setImperfection("ego", 0.0)
        if d.action_step:
            vt.setActionStepLength("hw", d.action_step, True)
        if d.speed_dev:   # each car's own desired speed (_set_desired_speed): the type's cap must not clip it
            vt.setMaxSpeed("hw", _ROAD_SPEED_LIMIT)

    def _add_car(self, ls, vid: str, route: str, depart_pos: str) -> None:
        """Insert a highway car at the model's speed. With speed_dev, its desired speed is drawn ~ speed (1 +
        speed_dev z), z ~ N(0, 1) clipped to +-3, from the episode's driver generator (its own child of the seed:
        the other draws are unchanged), and it departs at no more than that; SUMO's desired speed is the road's
        limit times the car's speed factor."""
        model = self._model
        speed = model.speed
        desired = None
        if model.driver.speed_dev:
            z = float(np.clip(self._driver_rng.standard_normal(), -3.0, 3.0))
            desired = model.speed * (1.0 + model.driver.speed_dev * z)
            speed = min(speed, desired)
        ls.vehicle.add(vid, route, typeID="hw", depart="now", departPos=depart_pos, departSpeed=repr(speed),
                       departLane="0")
        if desired is not None:
            ls.vehicle.setSpeedFactor(vid, desired / _ROAD_SPEED_LIMIT)

    # ------------------------------------------------------------------ observation
    def _snapshot(self, ls, tick: int) -> WorldSnapshot:
        g = self.geometry
        v = ls.vehicle
        ex, ey = v.getPosition(EGO)
        ego = VehicleState(EGO, ex, ey, v.getDistance(EGO), v.getSpeed(EGO), self._ego_a, self.params.ego.length)
        rng = self.params.sensor_range
        others = []
        of_floats = VehicleState.of_floats   # the constructor for fields of the right types (libsumo gives floats)
        for vid in v.getIDList():
            if vid == EGO:
                continue
            x, y = v.getPosition(vid)
            if not in_sensor_range(x, y, ex, ey, rng):
                continue
            others.append(of_floats(vid, x, y, g.s_offset + x, v.getSpeed(vid), v.getAcceleration(vid),
                                    v.getLength(vid)))
        others.sort(key=lambda c: c.s)
        return WorldSnapshot(time=round(tick * self._dt, 9), tick=tick, episode_id=self._episode_id,
                             merge_s=g.merge_s, goal_s=g.goal_s, ego=ego, others=tuple(others), dt=self._dt,
                             sensor_range=self.params.sensor_range, path=g.path, conflict_s=g.conflict_s)

    def _update_metrics(self, snap: WorldSnapshot) -> None:
        m, e = self.metrics, snap.ego
        m.imposed.update(e.s, snap.merge_s, snap.others)
        for c in snap.others:
            m.max_highway_brake = max(m.max_highway_brake, -c.accel)
            gap = route_gap(e.s, e.length, c.s, c.length, snap.merge_s)
            if gap < m.min_gap:
                m.min_gap = gap
