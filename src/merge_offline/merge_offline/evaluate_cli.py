"""Evaluate an agent in-process over N episodes of a traffic model (parallel worker processes, one libsumo each).

    scripts/evaluate.py --agent st --traffic heavy --episodes 500 --seed 0 --workers 2 --json runs/eval/st-heavy.json

Episode k uses scenario seed seed + k, so results are identical whatever the worker count, and two agents evaluated
with the same --seed see the same traffic (paired comparison).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from merge_world.cli import at_least
from merge_world.progress import progress
from merge_world.seeds import guard_test_range
from merge_world.provenance import provenance


def rl_model_of(options: dict) -> str:
    """What the JSON records as the RL policy: its folder, or the switch and the policies it chooses among."""
    if options.get("switch"):
        return "switch: ddpg_policy.param.yaml's switch_models"
    return options.get("model_dir") or f"models/{options['trained_on']}"


def main(argv=None) -> int:
    from merge_offline.agents import AGENTS
    from merge_offline.evaluation import evaluate
    from sumo_bridge.metrics import format_summary, summarize
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agent", default="st", choices=AGENTS + ("all",),
                    help="'all': rl, st and combined on the same episodes (paired)")
    ap.add_argument("--model", type=Path, help="RL artefact folder (default: models/<--trained-on>)")
    ap.add_argument("--trained-on", default=None, help="traffic model whose shipped RL weights to use (default: --traffic)")
    ap.add_argument("--switch", action="store_true", help="rl and combined: the traffic switch over the shipped "
                    "policies (the policy of the traffic sensed each tick, ST where none fits) instead of one policy")
    ap.add_argument("--traffic", default="heavy", help="a traffic model: sumo_bridge's config/traffic_models.yaml, "
                    "or one of --traffic-file")
    ap.add_argument("--traffic-file", type=Path, help="your traffic models (the shipped file's format), added to the "
                    "shipped ones for this evaluation and its workers")
    ap.add_argument("--sensor", default=None, help="what the agent sees of the highway cars: a sensor model of "
                    "sumo_bridge's config/sensor_models.yaml (perfect, moderate, strong; default perfect)")
    ap.add_argument("--episodes", type=at_least(1), default=100)
    ap.add_argument("--seed", type=at_least(0), default=0)
    ap.add_argument("--workers", type=at_least(1), default=min(2, os.cpu_count() or 1))
    ap.add_argument("--backend", default="local", choices=("local", "ray"))
    ap.add_argument("--address", help="Ray cluster address (with --backend ray); default: a local Ray instance")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if a.switch and (a.model or a.trained_on):
        ap.error("--switch chooses among the shipped policies: not with --model or --trained-on")
    guard_test_range("evaluate", a.seed, a.episodes, decides=False)
    from merge_world.config import ConfigError
    from sumo_bridge.scenario import export_traffic_file, load_traffic_models, traffic_model
    try:   # here, before any worker: a bad model's error is this command's, with the file and field named
        if a.traffic_file:
            export_traffic_file(a.traffic_file)   # the workers inherit it
        traffic_model(a.traffic, load_traffic_models())
        if a.sensor:
            from sumo_bridge.sensor import SENSOR_ENV, sensor_model
            sensor_model(a.sensor)
            os.environ[SENSOR_ENV] = a.sensor                                  # the workers inherit it
    except ConfigError as exc:
        print(f"evaluate: {exc}", file=sys.stderr)
        return 2
    prov = provenance(sys.argv if argv is None else [ap.prog, *argv])
    options = {"trained_on": a.trained_on or a.traffic}
    if a.model:
        options["model_dir"] = str(a.model)
    if a.switch:
        options = {"switch": True}
    docs = []
    for agent in (("rl", "st", "combined") if a.agent == "all" else (a.agent,)):
        t0 = time.perf_counter()
        # on stderr, gone before the summary prints (stdout stays exactly the summary)
        try:
            with progress(total=a.episodes, desc=f"{agent} on {a.traffic}", leave=False) as bar:
                results = evaluate(agent, a.traffic, a.episodes, a.seed, a.workers, options, a.backend, a.address,
                                   bar=bar)
        except ConfigError as exc:   # raised in a worker too: its own message, not "the workers died"
            print(f"evaluate: {exc}", file=sys.stderr)
            return 2
        wall = time.perf_counter() - t0
        s = summarize(results)
        print(format_summary(s, f"{agent} on {a.traffic}, seeds {a.seed}..{a.seed + a.episodes - 1}"))
        print(f"  wall {wall:.1f} s ({a.episodes / wall:.1f} episodes/s with {a.workers} workers)")
        docs.append({"agent": agent, "traffic": a.traffic, "sensor": a.sensor or "perfect", "episodes": a.episodes,
                     "seed": a.seed,
                     "rl_model": rl_model_of(options) if agent != "st" else None,
                     "workers": a.workers, "wall_s": wall, "code_revision": prov["code_revision"],
                     "provenance": prov, **s,
                     "per_episode": results})
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(docs[0] if len(docs) == 1 else docs, indent=1))
    return 0
