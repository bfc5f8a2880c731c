"""ROS 2 message types by name, without rosidl_runtime_py (no wheel): the ros2msg schema text of a type from the
ament prefixes, its generated Python class, and the canonical name. The shared code of every node and tool that
handles topics of any type as raw CDR (the recorder, the replay, the live view).

Schema text is the standard ROS 2 MCAP / Foxglove ("ros2msg") concatenation that rosbag2 and foxglove_bridge write:
the type's .msg file, then for every (recursive) dependency a line of 80 '=', a line ``MSG: pkg/Name`` and that
type's .msg file. It is read from ``<prefix>/share/<pkg>/msg/<Name>.msg`` of every prefix on AMENT_PREFIX_PATH
(plus $VIRTUAL_ENV).

Imports neither rclpy nor a message package at import time.
"""
from __future__ import annotations

import importlib
import os
import re
from functools import lru_cache
from pathlib import Path

SEPARATOR = "=" * 80
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring", "time", "duration"}



class UnknownType(LookupError):
    """No .msg definition (or no Python class) for a message type."""



def split_type(type_name: str) -> tuple[str, str]:
    """'pkg/msg/Name' or 'pkg/Name' -> ('pkg', 'Name')."""
    parts = type_name.strip().split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise UnknownType(f"not a message type name: {type_name!r} (expected pkg/msg/Name)")


def ament_prefixes() -> list[Path]:
    seen, out = set(), []
    for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) + [os.environ.get("VIRTUAL_ENV", "")]:
        if p and p not in seen:
            seen.add(p)
            out.append(Path(p))
    return out


def find_msg_file(pkg: str, name: str) -> Path:
    for prefix in ament_prefixes():
        f = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if f.is_file():
            return f
    raise UnknownType(f"no definition {pkg}/msg/{name}.msg under the ament prefixes (AMENT_PREFIX_PATH)")


def _field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """The (pkg, Name) of every non-primitive field type in a .msg text, in order."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()[0]
        tok = re.sub(r"\[.*\]$", "", tok)       # arrays: T[], T[3], T[<=3]
        tok = tok.split("<=", 1)[0]             # bounded strings: string<=10
        if tok in PRIMITIVES:
            continue
        if "/" in tok:
            out.append(split_type(tok))
        elif tok == "Header":
            out.append(("std_msgs", "Header"))
        else:
            out.append((pkg, tok))
    return out


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The concatenated ros2msg definition of ``type_name`` (pkg/msg/Name), dependencies depth-first, each once."""
    pkg, name = split_type(type_name)
    main = find_msg_file(pkg, name).read_text()
    order: list[tuple[str, str]] = []
    texts: dict[tuple[str, str], str] = {}

    def visit(p: str, n: str, text: str) -> None:
        for dep in _field_types(text, p):
            if dep in texts or dep == (pkg, name):
                continue
            texts[dep] = find_msg_file(*dep).read_text()
            order.append(dep)
            visit(dep[0], dep[1], texts[dep])
    visit(pkg, name, main)
    parts = [main.rstrip("\n")]
    for p, n in order:
        parts.append(f"{SEPARATOR}\nMSG: {p}/{n}\n{texts[(p, n)].rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


@lru_cache(maxsize=None)
def import_message_type(type_name: str):
    """The generated Python class of pkg/msg/Name; UnknownType if the package is not importable."""
    pkg, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise UnknownType(f"{pkg}/msg/{name}: no Python message class ({exc})") from exc


def canonical_type(type_name: str) -> str:
    pkg, name = split_type(type_name)
    return f"{pkg}/msg/{name}"
