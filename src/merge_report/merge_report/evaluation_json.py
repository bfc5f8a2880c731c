"""Results of ``scripts/evaluate.py --json`` as the report reads them: one object per agent (``agent``, ``traffic``,
the summary figures with their 95% intervals, ``per_episode``), or a list of them (``--agent all``), from one file
or several. Groups are by agent, or by agent and traffic model when the files hold several traffic models; the
episodes of one group from several files are pooled (their seeds pair with the other agents' by value)."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ReportInputError

REQUIRED = {"outcome": str, "seed": int}
NUMERIC = ("mean_abs_jerk", "time_to_merge")


@dataclass
class Evaluation:
    groups: dict[str, list[dict]] = field(default_factory=dict)   # label -> per-episode rows
    documents: dict[str, list[dict]] = field(default_factory=dict)  # label -> the evaluate objects it came from
    sources: list[Path] = field(default_factory=list)


def _number(x) -> bool:
    return x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))


def _check_row(where: str, i: int, row) -> None:
    if not isinstance(row, dict):
        raise ReportInputError(f"{where}: per_episode[{i}] is not an object")
    for key, kind in REQUIRED.items():
        if key not in row:
            raise ReportInputError(f"{where}: per_episode[{i}] has no {key!r}")
        if not isinstance(row[key], kind) or isinstance(row[key], bool):
            raise ReportInputError(f"{where}: per_episode[{i}].{key} is {row[key]!r}, not a {kind.__name__}")
    for key in NUMERIC:
        if key not in row:
            raise ReportInputError(f"{where}: per_episode[{i}] has no {key!r}")
        if not _number(row[key]):
            raise ReportInputError(f"{where}: per_episode[{i}].{key} is {row[key]!r}, not a number")
    rules = row.get("rules")
    if rules is not None and not (isinstance(rules, dict) and all(isinstance(v, int) for v in rules.values())):
        raise ReportInputError(f"{where}: per_episode[{i}].rules is not an object of tick counts")


def _documents(path: Path) -> list[dict]:
    if not path.is_file():
        raise ReportInputError(f"{path}: no such file")
    try:
        data = json.loads(path.read_text())
    except UnicodeDecodeError as exc:
        raise ReportInputError(f"{path}: neither an MCAP recording (no MCAP magic) nor JSON text ({exc})") from exc
    except json.JSONDecodeError as exc:
        what = "valid JSON" if path.suffix == ".json" else "an MCAP recording (no MCAP magic) nor valid JSON"
        raise ReportInputError(f"{path}: {'not' if path.suffix == '.json' else 'neither'} {what} ({exc})") from exc
    docs = data if isinstance(data, list) else [data]
    shape = "an object with 'agent' and 'per_episode', or a list of them (scripts/evaluate.py --json)"
    if not docs:
        raise ReportInputError(f"{path}: an empty list; expected {shape}")
    for n, d in enumerate(docs):
        where = f"{path}" + (f" [{n}]" if isinstance(data, list) else "")
        if not isinstance(d, dict) or "per_episode" not in d or not isinstance(d.get("agent"), str):
            got = type(d).__name__ if not isinstance(d, dict) else "keys " + ", ".join(sorted(map(str, d))[:8])
            raise ReportInputError(f"{where}: not an evaluate result ({got}); expected {shape}")
        rows = d["per_episode"]
        if not isinstance(rows, list) or not rows:
            raise ReportInputError(f"{where}: agent {d['agent']!r} has no episodes in 'per_episode'")
        for i, row in enumerate(rows):
            _check_row(f"{where} agent {d['agent']!r}", i, row)
    return docs


def load_evaluations(paths: list[str | Path]) -> Evaluation:
    loaded = [(Path(p), d) for p in paths for d in _documents(Path(p))]
    traffics = {str(d.get("traffic", "")) for _, d in loaded}
    ev = Evaluation(sources=[Path(p) for p in paths])
    for _, d in loaded:
        label = d["agent"] if len(traffics) == 1 else f"{d['agent']} ({d.get('traffic', '?')})"
        rows = [{**r, "time_to_merge": math.nan if r["time_to_merge"] is None else r["time_to_merge"],
                 "traffic_model": r.get("traffic_model", d.get("traffic", ""))} for r in d["per_episode"]]
        ev.groups.setdefault(label, []).extend(rows)
        ev.documents.setdefault(label, []).append(d)
    return ev
