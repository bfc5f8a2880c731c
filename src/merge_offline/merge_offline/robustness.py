"""The robustness report: the agents in traffic and under sensors they were not trained for, paired on the same seeds.

    merge_robustness [--episodes 500] [--seed 40000000] [--workers 2] [--sections traffic,noise]
                     [--traffic T1,T2,..] [--budget-min M] [--cache runs/robustness]
                     [--out docs/robustness.md] [--json docs/robustness.json]

Sections:
- traffic: every traffic model of sumo_bridge's traffic_models.yaml (the paper's five), traffic_models_idm.yaml
  (the same under SUMO's IDM) and traffic_models_unseen.yaml (four no policy was trained on), times the agents ST,
  RL, the paper's combined agent and the product's (Algorithm 1 with the liveness rule and the traffic switch over
  the shipped policies; docs/liveness.md, docs/traffic_switch.md). RL and the paper's combined agent run the policy
  of the traffic model's own name (an IDM model: the Krauss model it copies; an unseen one: the heavy policy, the
  graph's default);
- noise: the sensor models moderate and strong (sumo_bridge's sensor_models.yaml) on the paper's five models, for
  ST and the product's combined agent.

Each cell (an agent on a traffic model under a sensor) is evaluated once and cached in --cache under a key of what
decides its result (the agent's configuration, the policies' sha256, the code of the agents' packages, the
episodes and the seed), so the report runs in parts: --budget-min starts no further cell after M minutes (one at
least), and the next run resumes with the cells not cached. The report is written once every cell is there. Per cell: crash, merge
and timeout rates, mean |jerk|, time to merge, the imposed-braking rate, and the paired differences against ST on
the same seeds (crash rate, mean |jerk|, time to merge where both merged) with 95% intervals; then the targets:
the product's combined agent with no crash and no timeout where ST has none and a time to merge not worse than ST's
(in every cell), and no crash under noise that ST avoids on the same seed.

The default seeds are the test range: the report is generated once, at the end, and nothing is changed because of
it; any decision before it looks at validation seeds (--seed 10000000 and up).
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

from merge_world.cli import at_least
from merge_world.seeds import TEST, guard_test_range

PAPER_TRAFFIC = ("heavy", "medium", "low", "moderate", "fast")
SENSORS = ("moderate", "strong")
TRAFFIC_AGENTS = ("st", "rl", "combined (paper)", "combined (product)")
NOISE_AGENTS = ("st", "combined (product)")
EPISODE_FIELDS = ("seed", "outcome", "mean_abs_jerk", "time_to_merge", "imposed_max_brake", "hard_braking_cars")
PRODUCT = "combined (product)"


def agent_of(variant: str, policy: str) -> tuple[str, dict]:
    """(agent name, make_agent options) of a report agent; ``policy``: the one policy of the rl and paper cells."""
    from merge_offline.agents import paper_st_config, paper_supervisor_config
    if variant == "st":
        return "st", {}
    if variant == "rl":
        return "rl", {"trained_on": policy}
    if variant == "combined (paper)":
        return "combined", {"trained_on": policy, "st_config": paper_st_config(),
                            "supervisor_config": paper_supervisor_config()}
    if variant == PRODUCT:
        return "product", {}
    raise ValueError(f"unknown agent {variant!r}")


def policy_for(traffic: str) -> str:
    """The one policy a traffic model's rl and paper cells run: its own, its Krauss model's for an IDM copy, else
    the heavy one (the graph's default)."""
    base = traffic[:-4] if traffic.endswith("_idm") else traffic
    return base if base in PAPER_TRAFFIC else "heavy"


@dataclasses.dataclass(frozen=True)
class Cell:
    section: str      # traffic | noise
    traffic: str
    sensor: str       # perfect | a sensor model
    agent: str        # one of TRAFFIC_AGENTS

    @property
    def name(self) -> str:
        return f"{self.agent} on {self.traffic}" + ("" if self.sensor == "perfect" else f" ({self.sensor} sensor)")


def cells(sections: list[str], traffic: list[str]) -> list[Cell]:
    out = []
    if "traffic" in sections:
        out += [Cell("traffic", t, "perfect", ag) for t in traffic for ag in TRAFFIC_AGENTS]
    if "noise" in sections:
        out += [Cell("noise", t, s, ag) for s in SENSORS for t in traffic if t in PAPER_TRAFFIC for ag in NOISE_AGENTS]
    return out


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:12]


def artefact_hash(folder) -> str:
    """sha256 of a policy artefact's actor and metadata (its traffic signature decides the switch's choice)."""
    h = hashlib.sha256()
    for name in ("actor.pt", "metadata.json"):
        h.update((Path(folder) / name).read_bytes())
    return h.hexdigest()[:12]


def cell_key(cell: Cell, code: str, episodes: int, seed: int) -> str:
    """What decides a cell's result: its agent's configuration and policies (sha256 of each artefact's actor and
    metadata, the switch's as the installed parameter file lists them), the code of the agents' packages, the
    episodes and the seed (the installed parameter files, the switch's tolerances among them, are in the code's
    hash). A changed default, a re-trained model or changed code is evaluated afresh, never served from an old
    cell."""
    from merge_offline.agents import default_model_dir, default_st_config, default_switch_dirs, \
        product_supervisor_config
    name, options = agent_of(cell.agent, policy_for(cell.traffic))
    config = {k: dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v for k, v in options.items()}
    if name != "rl" and "st_config" not in config:
        config["st_config"] = dataclasses.asdict(dataclasses.replace(default_st_config(), warmup=False))
    if name == "product":
        config["supervisor_config"] = dataclasses.asdict(product_supervisor_config())
        config["switch_models"] = [artefact_hash(d) for d in default_switch_dirs()]
    elif name != "st":
        config["weights"] = artefact_hash(default_model_dir(options["trained_on"]))
    return _digest({"cell": dataclasses.asdict(cell), "agent": name, "config": config, "code": code,
                    "episodes": episodes, "seed": seed})


def evaluate_cell(cell: Cell, episodes: int, seed: int, workers: int, bar=None) -> dict:
    """A cell's summary and per-episode rows. The sensor reaches the workers through the environment."""
    from merge_offline.evaluation import evaluate
    from sumo_bridge.metrics import summarize
    from sumo_bridge.sensor import SENSOR_ENV
    name, options = agent_of(cell.agent, policy_for(cell.traffic))
    before = os.environ.get(SENSOR_ENV)
    os.environ[SENSOR_ENV] = cell.sensor
    t0 = time.perf_counter()
    try:
        rows = evaluate(name, cell.traffic, episodes, seed, workers, options, bar=bar)
    finally:
        if before is None:
            os.environ.pop(SENSOR_ENV, None)
        else:
            os.environ[SENSOR_ENV] = before
    s = summarize(rows)
    s.update(wall_s=time.perf_counter() - t0, workers=workers, cell=dataclasses.asdict(cell),
             per_episode=[[r.get(k) for k in EPISODE_FIELDS] for r in rows])
    return s


def load_cached(path: Path) -> dict | None:
    """A cached cell, or None when there is none; an unreadable one is said and evaluated again."""
    if not path.is_file():
        return None
    try:
        s = json.loads(path.read_text())
        if not isinstance(s, dict) or "per_episode" not in s:
            raise ValueError("no per_episode rows")
        return s
    except (OSError, ValueError) as exc:
        print(f"robustness: cached cell {path} is unreadable ({exc}): evaluated again", file=sys.stderr)
        return None


# ---------------------------------------------------------------------------------------------------- the report
def rows_of(s: dict) -> list[dict]:
    return [dict(zip(EPISODE_FIELDS, e)) for e in s["per_episode"]]


def _pct(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.1f}"


def _num(x, digits=2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _diff(d: dict, digits: int, scale: float = 1.0) -> str:
    if not d["n"]:
        return "-"
    m, lo, hi = (scale * v for v in (d["mean"], *d["ci95"]))
    short = {"better": "better", "worse": "worse", "no difference shown": "no diff."}[d["verdict"]]
    return f"{m:+.{digits}f} [{lo:+.{digits}f}, {hi:+.{digits}f}] {short}"


def compare_to_st(s: dict, st: dict) -> dict:
    from merge_world.statistics import paired_rate_difference, paired_summary
    mine, base = rows_of(s), rows_of(st)
    p = paired_summary(mine, base)
    by_seed = {r["seed"]: r for r in base}
    return {"crashed": paired_rate_difference(mine, base, "crashed"),
            "timed_out": paired_rate_difference(mine, base, "timed_out"),
            "mean_abs_jerk": p["mean_abs_jerk"], "time_to_merge": p["time_to_merge"],
            "crashes_st_avoids": sum(r["outcome"] == "crashed" and by_seed[r["seed"]]["outcome"] != "crashed"
                                     for r in mine if r["seed"] in by_seed)}


def targets(section: str, s: dict, st: dict, vs: dict) -> list[tuple[str, bool]]:
    """The product's targets in one cell, (what, met): in every cell 0 crashes and 0 timeouts where ST has none and
    a time to merge not worse than ST's; under a noisy sensor also no crash that ST avoids on the same seed."""
    out = []
    if st["crash_rate"] == 0:
        out.append(("0 crashes where ST has none", s["crash_rate"] == 0))
    if st["timeout_rate"] == 0:
        out.append(("0 timeouts where ST has none", s["timeout_rate"] == 0))
    out.append(("time to merge not worse than ST's (paired 95% CI)", vs["time_to_merge"]["verdict"] != "worse"))
    if section == "noise":
        out.append(("no crash that ST avoids on the same seed", vs["crashes_st_avoids"] == 0))
    return out


def report(results: dict[Cell, dict], episodes: int, seed: int, made: dict, wall_s: float) -> tuple[str, dict]:
    header = ("| traffic | agent | crashed % | merged % | timed out % | mean abs jerk | time to merge (s) | "
              "crash - ST's (points) | jerk - ST's | time to merge - ST's (s) | imposed > 3 m/s^2 % |")
    rule = "|---|---|---:|---:|---:|---:|---:|---|---|---|---:|"
    lines = ["# Robustness: traffic and sensors the policies were not trained for", "",
             f"{episodes} episodes per cell, scenario seeds {seed}..{seed + episodes - 1} (the same episodes for every "
             f"agent and sensor), written by `{made['command']}` on {made['date']} at revision "
             f"`{made['code_revision']}`. The cells' evaluations took {sum(v['wall_s'] for v in results.values()) / 60:.0f}"
             f" min in all ({', '.join(sorted({str(v['workers']) for v in results.values()}))} workers); this run "
             f"{wall_s / 60:.0f} min. Differences are paired against ST on the same seeds, mean [95% interval]; "
             "'better' or 'worse' only where the interval excludes 0; time to merge where both merged. The policy of "
             "RL and the paper's combined agent: the traffic model's own (an IDM copy: its Krauss model's; an unseen "
             "model: heavy). The product's combined agent: Algorithm 1 with the liveness rule, the traffic switch "
             "over the five shipped policies.", ""]
    doc: dict = {"provenance": made, "episodes": episodes, "seed": seed, "cells": [], "targets_missed": []}
    sections = {"traffic": "By traffic (perfect sensor)", "noise": "By sensor noise (the paper's five models)"}
    for section, title in sections.items():
        mine = [c for c in results if c.section == section]
        if not mine:
            continue
        lines += [f"## {title}", "", header, rule]
        for c in mine:
            s = results[c]
            st = results[Cell(section, c.traffic, c.sensor, "st")]
            vs = compare_to_st(s, st) if c.agent != "st" else None
            label = c.traffic + ("" if c.sensor == "perfect" else f", {c.sensor}")
            lines.append(f"| {label} | {c.agent} | {_pct(s['crash_rate'])} | {_pct(s['merge_rate'])} | "
                         f"{_pct(s['timeout_rate'])} | {_num(s['mean_abs_jerk'], 3)} | {_num(s['time_to_merge'])} | "
                         + (" | ".join([_diff(vs["crashed"], 1, 100), _diff(vs["mean_abs_jerk"], 3),
                                        _diff(vs["time_to_merge"], 2)]) if vs else "- | - | -")
                         + f" | {_pct(s.get('hard_braking_rate'))} |")
            entry = {"cell": dataclasses.asdict(c), "summary": {k: v for k, v in s.items() if k != "per_episode"},
                     "vs_st": vs}
            if c.agent == PRODUCT:
                entry["targets"] = [{"target": t, "met": ok} for t, ok in targets(section, s, st, vs)]
                doc["targets_missed"] += [f"{c.name}: {t['target']}" for t in entry["targets"] if not t["met"]]
            doc["cells"].append(entry)
        lines.append("")
    missed = doc["targets_missed"]
    lines += ["## Targets of the product's combined agent", "",
              "Every cell met its targets." if not missed else
              f"{len(missed)} target(s) missed:\n" + "\n".join(f"- {m}" for m in missed), ""]
    return "\n".join(lines), doc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=at_least(1), default=500, help="episodes per cell")
    ap.add_argument("--seed", type=at_least(0), default=TEST.start,
                    help="first scenario seed (default: the test range, looked at once, for the report)")
    ap.add_argument("--workers", type=at_least(1), default=2)
    ap.add_argument("--sections", default="traffic,noise", help="comma-separated: traffic, noise")
    ap.add_argument("--traffic", default=None, help="comma-separated traffic models (default: every model of the "
                    "shipped, IDM and unseen files)")
    ap.add_argument("--budget-min", type=float, default=None, help="start no further cell after this many minutes "
                    "(one cell at least; the next run resumes from the cache)")
    ap.add_argument("--cache", type=Path, default=Path("runs/robustness"))
    ap.add_argument("--out", type=Path, default=Path("docs/robustness.md"))
    ap.add_argument("--json", type=Path, default=Path("docs/robustness.json"))
    a = ap.parse_args(argv)
    guard_test_range("robustness", a.seed, a.episodes, decides=False)
    from merge_offline.paper_tables import code_hash
    from merge_offline.traffic_catalog import select_traffic
    from merge_world.config import ConfigError
    from merge_world.progress import progress, write_above
    from merge_world.provenance import provenance
    made = provenance(sys.argv if argv is None else ["merge_robustness", *argv])
    sections = [s.strip() for s in a.sections.split(",") if s.strip()]
    unknown = sorted(set(sections) - {"traffic", "noise"})
    if unknown or not sections:
        print(f"robustness: --sections: unknown section(s) {', '.join(unknown) or '(none given)'}; known: traffic, "
              f"noise", file=sys.stderr)
        return 2
    try:
        traffic = select_traffic(a.traffic)
    except ConfigError as exc:
        print(f"robustness: {exc}", file=sys.stderr)
        return 2
    a.cache.mkdir(parents=True, exist_ok=True)
    code = code_hash()
    t_start = time.perf_counter()
    todo, results = [], {}
    for c in cells(sections, traffic):
        path = a.cache / f"{c.agent.replace(' ', '_').replace('(', '').replace(')', '')}-{c.traffic}-{c.sensor}-" \
                         f"{cell_key(c, code, a.episodes, a.seed)}.json"
        cached = load_cached(path)
        if cached is not None:
            results[c] = cached
        else:
            todo.append((c, path))
    write_above(f"robustness: {len(results)} cells cached, {len(todo)} to evaluate")
    with progress(total=len(todo) * a.episodes, desc="robustness") as bar:
        for k, (c, path) in enumerate(todo):
            if k and a.budget_min is not None and time.perf_counter() - t_start > 60 * a.budget_min:
                break   # (every run evaluates one cell at least: it always makes progress)
            bar.set_description(c.name)
            s = evaluate_cell(c, a.episodes, a.seed, a.workers, bar)
            s.update(code_sha256=code, code_revision=made["code_revision"])
            tmp = path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(s, indent=1))
            os.replace(tmp, path)
            results[c] = s
            write_above(f"{c.name:45s} crash {_pct(s['crash_rate'])}%  timeout {_pct(s['timeout_rate'])}%  "
                        f"jerk {_num(s['mean_abs_jerk'], 3)}  ttm {_num(s['time_to_merge'])}  ({s['wall_s']:.0f} s)")
    left = [c for c, _ in todo if c not in results]
    if left:
        print(f"robustness: {len(left)} of {len(left) + len(results)} cells left (budget reached): run the same "
              f"command again to resume; no report written")
        return 0
    ordered = {c: results[c] for c in cells(sections, traffic)}
    text, doc = report(ordered, a.episodes, a.seed, made, time.perf_counter() - t_start)
    for path, body in ((a.out, text), (a.json, json.dumps(doc, indent=1))):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(body + "\n")
    print(text)
    print(f"wrote {a.out} and {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
