"""The vehicle model every part of the stack shares: the ego's limits, the prediction model f-hat's parameters, and
how the highway car behind the ego reacts to it (the courtesy cost and check, ``merge_world.courtesy``).

One file, ``share/merge_world/config/vehicle_model.yaml`` (override with a node's ``vehicle_model_file``
parameter or a tool's option), read by the bridge (it clips the commands to these limits), the planners (their
constraints and their prediction of the others), the policy's rollout and the supervisor's checks. Two parts that
disagree on the limits would plan motions the simulator does not execute.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from .config import ConfigError, from_dict, load_yaml, resolve_path, share_file
from .courtesy import FollowerModel
from .kinematics import EgoLimits
from .prediction import PredictionParams

PACKAGE = "merge_world"
DEFAULT_FILE = "config/vehicle_model.yaml"


@dataclass(frozen=True)
class VehicleModel:
    limits: EgoLimits = field(default_factory=EgoLimits)               # the ego's speed, acceleration, jerk limits
    prediction: PredictionParams = field(default_factory=PredictionParams)  # f-hat: how the other cars move
    follower: FollowerModel = field(default_factory=FollowerModel)     # how the car behind the ego reacts to it


PAPER_MODEL = VehicleModel()   # the paper's values (Section VI); the shipped file holds the same numbers


def default_vehicle_model_file() -> Path:
    return share_file(PACKAGE, DEFAULT_FILE)


def load_vehicle_model(path: str | Path | None = None) -> VehicleModel:
    """The vehicle model from ``path`` (``package://`` URLs allowed; empty or None: the installed default)."""
    file = resolve_path(path, "vehicle_model_file") if path else default_vehicle_model_file()
    return _load(str(file))


@lru_cache(maxsize=8)
def _load(file: str) -> VehicleModel:
    data = load_yaml(file)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: expected a mapping with keys limits and prediction")
    return from_dict(VehicleModel, data, "vehicle_model")
