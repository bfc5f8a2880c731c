"""Typed, validated configuration: YAML -> frozen dataclasses, with errors that name the bad key.

Every node and tool of the stack loads its parameters through :func:`from_dict`, so an unknown key, a wrong type
or an out-of-range value stops start-up with a message like ``traffic_models.heavy.headway_min: expected a number``.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration file or mapping is invalid; the message names the offending key."""


def param(default, description: str, *, range: tuple | None = None, default_factory=None) -> dataclasses.Field:
    """A field of a parameter dataclass with what a node declares for it (merge_world.ros_io.declare_params puts
    it into the ParameterDescriptor that ``ros2 param describe`` shows): its description and an optional (low,
    high) range. ROS-free, so the planners' core configurations document their fields too."""
    meta = {"description": description, "range": range}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def from_dict(cls: type[T], data: Any, where: str) -> T:
    """Build dataclass ``cls`` from a mapping, rejecting unknown keys and wrong types (recursively)."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls} is not a dataclass")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(str, unknown))}; known: {', '.join(sorted(fields))}")
    hints = typing.get_type_hints(cls)
    kwargs = {name: _coerce(hints[name], value, f"{where}.{name}") for name, value in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:  # a range check of this level; nested levels already named their place
        if str(exc).startswith(where.split(".")[0]):
            raise
        raise ConfigError(f"{where}: {exc}") from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(args[0], value, where)
    if dataclasses.is_dataclass(tp):
        return value if isinstance(value, tp) else from_dict(tp, value, where)
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {type(value).__name__}")
        (item_tp, *_) = typing.get_args(tp) or (Any,)
        return tuple(_coerce(item_tp, v, f"{where}[{i}]") for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        _, val_tp = typing.get_args(tp)
        return {k: _coerce(val_tp, v, f"{where}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise ConfigError(f"{where}: must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def check(condition: bool, message: str) -> None:
    """Raise ConfigError(message) unless condition holds (for __post_init__ range checks)."""
    if not condition:
        raise ConfigError(message)


class _Yaml12FloatLoader(yaml.SafeLoader):
    """SafeLoader that also reads YAML 1.2 floats such as ``2e-5`` or ``1e6`` as numbers: PyYAML follows YAML 1.1,
    which needs a dot (``2.0e-5``) and would hand ``learning_rate: 2e-5`` to the config as a string. ROS 2's own
    parameter parser reads them as doubles, so the in-process loaders must too."""


_Yaml12FloatLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def parse_yaml(text: str) -> Any:
    """YAML text -> Python value (safe; YAML 1.2 floats with an exponent are numbers)."""
    return yaml.load(text, Loader=_Yaml12FloatLoader)


def parse_assignments(items, where: str) -> dict[str, Any]:
    """Parameter overrides written as on a ROS 2 command line, ``NAME:=VALUE`` (the value YAML, as rcl reads it) ->
    {name: value}; a malformed item, a value that is not YAML or a name given twice raises ConfigError naming it."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            raise ConfigError(f"{where}: expected NAME:=VALUE, got {item!r}")
        if name in out:
            raise ConfigError(f"{where}: {name!r} is given twice")
        try:
            out[name] = parse_yaml(value)
        except (yaml.YAMLError, IndexError, KeyError) as exc:   # PyYAML's constructors raise the last two on '!!'
            raise ConfigError(f"{where}: the value of {item!r} is not YAML: {exc}") from exc
    return out


def load_yaml(path: str | os.PathLike) -> Any:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        return parse_yaml(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {exc}") from exc


PACKAGE_URL = "package://"


def share_dir(package: str) -> Path:
    """The installed share/ folder of a ROS package, found through the ament index (AMENT_PREFIX_PATH)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError, LookupError) as exc:
        raise ConfigError(f"package {package!r} is not installed in any prefix of AMENT_PREFIX_PATH "
                          f"(source install/setup.bash): {exc}") from None


def resolve_path(text: str | os.PathLike, what: str = "path") -> Path:
    """A file or folder named by a parameter: ``package://PKG/REL`` (REL inside PKG's installed share/, as ROS
    names package resources), an absolute path, or a path relative to the working directory."""
    text = str(text)
    if text.startswith(PACKAGE_URL):
        package, _, rel = text[len(PACKAGE_URL):].partition("/")
        if not package or not rel:
            raise ConfigError(f"{what}: expected package://PACKAGE/RELATIVE_PATH, got {text!r}")
        return share_dir(package) / rel
    return Path(text).expanduser().absolute()


def share_file(package: str, rel: str) -> Path:
    """A file of a package's installed share/ folder, e.g. share_file("sumo_bridge", "config/scenario.yaml")."""
    return share_dir(package) / rel
