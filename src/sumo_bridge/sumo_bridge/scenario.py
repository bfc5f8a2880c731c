"""The merge scenario as data: traffic models and episode rules, loaded from the package's config/*.yaml
(installed to share/sumo_bridge/config). The ego's limits are the shared vehicle model's (merge_world.vehicle)."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from merge_world.config import ConfigError, check, from_dict, load_yaml, resolve_path, share_file
from merge_world.imposed_braking import ImposedBrakingRule

PACKAGE = "sumo_bridge"


def config_file(name: str) -> Path:
    """A file of this package's installed config folder (share/sumo_bridge/config/NAME)."""
    return share_file(PACKAGE, "config/" + name)


CAR_FOLLOWING_MODELS = ("krauss", "idm")   # SUMO's carFollowModel Krauss (the paper's) and IDM


@dataclass(frozen=True)
class DriverParams:
    """How the highway cars drive: SUMO's car-following model and its parameters, and the driver's imperfections.

    Both models read tau (Krauss: the reaction time its safe speed assumes; IDM: the desired time headway T),
    min_gap (the standstill gap s0), accel, decel and emergency_decel. IDM also reads delta (its acceleration
    exponent) and stepping (the internal integration step). Imperfections: sigma (Krauss's dawdling; IDM has none),
    action_step (drivers decide only every this many seconds, a reaction delay; 0: every simulation step) and
    speed_dev (each car's desired speed drawn around the model's speed with this relative spread; 0: all equal).
    """
    model: str = "krauss"        # carFollowModel: krauss | idm
    tau: float = 0.4             # s, reaction time (Krauss) / desired time headway (IDM)
    min_gap: float = 0.5         # m, standstill gap
    sigma: float = 0.0           # Krauss's driver imperfection (0 = deterministic)
    accel: float = 4.5           # m/s^2
    decel: float = 6.0           # m/s^2, comfortable braking
    emergency_decel: float = 6.0  # m/s^2
    length: float = 5.0          # m
    delta: float = 4.0           # IDM's acceleration exponent
    stepping: float = 0.25       # s, IDM's internal integration step
    action_step: float = 0.0     # s, how often a driver decides (0: every simulation step)
    speed_dev: float = 0.0       # relative spread of the desired speeds (0: every car drives the model's speed)

    def __post_init__(self) -> None:
        check(self.model in CAR_FOLLOWING_MODELS,
              f"model must be one of {', '.join(CAR_FOLLOWING_MODELS)}, got {self.model!r}")
        check(self.tau > 0, "tau must be > 0")
        check(self.min_gap >= 0, "min_gap must be >= 0")
        check(0 <= self.sigma <= 1, "sigma must be in [0, 1]")
        check(self.accel > 0 and self.decel > 0 and self.emergency_decel >= self.decel,
              "need accel > 0, decel > 0, emergency_decel >= decel")
        check(self.length > 0, "length must be > 0")
        check(0 < self.delta <= 10, "delta must be in (0, 10]")
        check(0 < self.stepping <= 1, "stepping must be in (0, 1] s")
        check(0 <= self.action_step <= 5, "action_step must be in [0, 5] s")
        check(0 <= self.speed_dev <= 0.5, "speed_dev must be in [0, 0.5]")
        if self.model == "idm":
            check(self.sigma == 0, "sigma is Krauss's imperfection; the IDM has none (use action_step or speed_dev)")
        else:
            defaults = DriverParams.__dataclass_fields__
            for name in ("delta", "stepping"):
                check(getattr(self, name) == defaults[name].default,
                      f"{name} is an IDM parameter; this driver's model is {self.model!r}")


@dataclass(frozen=True)
class TrafficModel:
    name: str
    headway_min: float           # s, front-to-front time gap, uniform in [headway_min, headway_max]
    headway_max: float           # s
    speed: float                 # m/s, desired and initial speed of the highway cars
    driver: DriverParams = field(default_factory=DriverParams)

    def __post_init__(self) -> None:
        check(0 < self.headway_min <= self.headway_max <= 600.0,
              f"need 0 < headway_min <= headway_max <= 600 s ({self.name})")
        check(0 < self.speed <= 30, f"speed must be in (0, 30] m/s ({self.name})")
        check(self.headway_min * self.speed > self.driver.length,
              f"headway_min * speed must exceed the car length, or cars overlap ({self.name})")
        check(self.speed * (1 + 3 * self.driver.speed_dev) <= 30,
              f"speed * (1 + 3 speed_dev) must be <= 30 m/s, the road's limit ({self.name})")

    def signature(self) -> dict:
        """What a policy trained on this model records of it for the traffic switch (merge_world.traffic_sensing):
        the speed and headway range the ego can sense; the driver is not sensed."""
        return {"speed": self.speed, "headway_min": self.headway_min, "headway_max": self.headway_max}


@dataclass(frozen=True)
class EgoParams:
    """How an episode's ego starts (its limits are the vehicle model's)."""
    length: float = 5.0             # m
    start_speed_min: float = 5.0    # m/s, initial speed ~ U(start_speed_min, start_speed_max)
    start_speed_max: float = 25.0

    def __post_init__(self) -> None:
        check(self.length > 0, "ego length must be > 0")
        check(0 <= self.start_speed_min <= self.start_speed_max, "ego start speeds out of order")


@dataclass(frozen=True)
class ScenarioParams:
    tick: float = 0.2                # s, simulation step
    time_limit: float = 100.0        # s, episode ends as timed out
    sensor_range: float = 125.0      # m, Euclidean, from the ego
    merge_distance: float = 50.0     # m past the junction (along the highway) at which the ego has merged
    conflict_lateral: float = 2.0    # m: the ego's route joins the highway where the lanes come this close
    highway_end_margin: float = 5.0  # m: cars are only pre-placed this far before the highway's end
    ego: EgoParams = field(default_factory=EgoParams)
    # what counts as braking the merge imposes on the highway cars behind the ego (merge_world.imposed_braking)
    imposed_braking: ImposedBrakingRule = field(default_factory=ImposedBrakingRule)

    def __post_init__(self) -> None:
        check(0 < self.tick <= 1.0, "tick must be in (0, 1] s")
        check(self.time_limit > 0, "time_limit must be > 0")
        check(self.sensor_range > 0, "sensor_range must be > 0")


TRAFFIC_FILE_ENV = "MERGE_TRAFFIC_FILE"   # a user's traffic models file (the tools' --traffic-file), for every process


def _read_traffic_models(path: Path) -> dict[str, TrafficModel]:
    data = load_yaml(path)
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"{path}: expected a mapping of traffic model names")
    models = {}
    for name, body in data.items():
        if not isinstance(body, dict):
            raise ConfigError(f"{path}: traffic_models.{name}: expected a mapping")
        try:
            models[str(name)] = from_dict(TrafficModel, {"name": str(name), **body}, f"traffic_models.{name}")
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
    return models


def export_traffic_file(path) -> None:
    """A tool's --traffic-file, for this process and the workers it starts (MERGE_TRAFFIC_FILE). ConfigError when
    the path holds os.pathsep, which separates the variable's files."""
    path = str(Path(path).absolute())
    if os.pathsep in path:
        raise ConfigError(f"--traffic-file {path}: a path with {os.pathsep!r} in it cannot be passed on "
                          f"({TRAFFIC_FILE_ENV} separates files with it); move or link the file elsewhere")
    os.environ[TRAFFIC_FILE_ENV] = path


def load_traffic_models(path: str | Path | None = None, extra: str | Path | None = None) -> dict[str, TrafficModel]:
    """The shipped traffic models (config/traffic_models.yaml, or ``path``) and a user's, from ``extra`` (default:
    $MERGE_TRAFFIC_FILE; several files separated by os.pathsep): models added without editing the checkout,
    validated alike. An added model may not reuse a name already loaded: the paper's models mean one thing in every
    table."""
    models = _read_traffic_models(resolve_path(path, "traffic file") if path else config_file("traffic_models.yaml"))
    # a path given is one file; the environment variable may hold several, separated by os.pathsep
    files = [str(extra)] if extra else [f for f in os.environ.get(TRAFFIC_FILE_ENV, "").split(os.pathsep) if f]
    for one in files:
        extra_path = resolve_path(one, "traffic file")
        mine = _read_traffic_models(extra_path)
        clash = sorted(set(mine) & set(models))
        if clash:
            raise ConfigError(f"{extra_path}: traffic model(s) {', '.join(clash)} are loaded already (shipped or "
                              f"from another file); give yours other names")
        models.update(mine)
    return models


def load_scenario(path: str | Path | None = None) -> ScenarioParams:
    path = resolve_path(path, "scenario file") if path else config_file("scenario.yaml")
    return from_dict(ScenarioParams, load_yaml(path), "scenario")


def traffic_model(name: str, models: dict[str, TrafficModel] | None = None) -> TrafficModel:
    models = models if models is not None else load_traffic_models()
    if name not in models:
        raise ConfigError(f"unknown traffic model {name!r}; known: {', '.join(sorted(models))}")
    return models[name]
