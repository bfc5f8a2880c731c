"""Golden trace: what the shipped agents compute, tick by tick, on a recorded set of episodes, so that a change made
for speed can be shown to change nothing (bit for bit).

Per episode (agent x traffic model x seed) it keeps, for every tick, the command sent (float.hex) and a digest of
everything the agent computed on the way: every ST plan (s, v, a, j, the lattice path, feasibility, source, cost,
min gap), every policy output of the rollout and, for the combined agent, Algorithm 1's rule. It keeps the episode's
result (EpisodeMetrics) as well. ``check`` re-runs the episodes and names the first tick that differs.

    merge_golden_trace --write test/data/golden_trace.json     # after a deliberate, documented change
    merge_golden_trace --check test/data/golden_trace.json     # exit 1 on the first difference

The episodes run on validation seeds (merge_world.seeds); nothing is decided on them, they are a regression record.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from merge_world.seeds import VALIDATION

AGENTS = ("st", "combined", "st_courteous", "combined_courteous")   # the last two: the courtesy extension on
TRAFFIC = ("heavy", "medium", "low", "moderate", "fast")
SEEDS = (VALIDATION.start + 7, VALIDATION.start + 8)


def _make(name: str, traffic: str):
    from merge_offline import agents
    if name.endswith("_courteous"):
        return agents.make_agent(name.removesuffix("_courteous"), trained_on=traffic,
                                 st_config=agents.courteous_st_config(),
                                 supervisor_config=agents.courteous_supervisor_config())
    return agents.make_agent(name, trained_on=traffic)


class _Digest:
    """A running sha256 over what one tick computed."""

    def __init__(self):
        self.h = hashlib.sha256()

    def arrays(self, *xs) -> None:
        for x in xs:
            if x is None:
                self.h.update(b"none")
            else:
                self.h.update(np.ascontiguousarray(np.asarray(x, dtype=np.float64)).tobytes())

    def text(self, *xs) -> None:
        for x in xs:
            self.h.update(repr(x).encode())

    def take(self) -> str:
        out = self.h.hexdigest()[:16]
        self.h = hashlib.sha256()
        return out


def _instrument(agent, digest: _Digest) -> None:
    """Route the agent's planner and policy through the digest (instance attributes; the classes are untouched)."""
    planner = getattr(agent, "planner", None)
    if planner is not None:
        plan = planner.plan

        def traced_plan(snapshot):
            p = plan(snapshot)
            digest.arrays(p.s, p.v, p.a, p.j, p.lattice_s)
            digest.text(bool(p.feasible), p.source, float(p.cost).hex(), float(p.min_gap).hex())
            return p
        planner.plan = traced_plan
    policy = getattr(agent, "policy", None)
    if policy is not None:
        def traced_policy(snapshot):
            u = policy(snapshot)
            digest.text(float(u).hex())
            return u
        agent.policy = traced_policy


class _TracedAgent:
    def __init__(self, agent, digest: _Digest):
        self.agent, self.digest, self.name = agent, digest, agent.name
        self.ticks: list[list[str]] = []
        _instrument(agent, digest)

    def reset(self) -> None:
        self.agent.reset()
        self.ticks = []

    def act(self, snapshot) -> float:
        jerk = float(self.agent.act(snapshot))
        self.ticks.append([jerk.hex(), self.digest.take()])
        return jerk


def _metrics(result: dict) -> dict:
    """The episode result with floats as hex (bit-exact, JSON-safe)."""
    return {k: (float(v).hex() if isinstance(v, float) else v) for k, v in sorted(result.items())}


def record(agents=AGENTS, traffic=TRAFFIC, seeds=SEEDS) -> dict:
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    sim = MergeSimulation()
    episodes = []
    try:
        for name in agents:
            for model in traffic:
                digest = _Digest()
                agent = _TracedAgent(_make(name, model), digest)
                for seed in seeds:
                    result = run_episode(sim, agent, model, seed, episode_id=0)
                    episodes.append({"agent": name, "traffic": model, "seed": seed, "ticks": agent.ticks,
                                     "result": _metrics(result)})
    finally:
        sim.close()
    return {"about": __doc__.splitlines()[0], "episodes": episodes}


def differences(expected: dict, actual: dict) -> list[str]:
    """One line per episode that differs: its first differing tick, or its result."""
    out = []
    have = {(e["agent"], e["traffic"], e["seed"]): e for e in actual["episodes"]}
    for e in expected["episodes"]:
        key = (e["agent"], e["traffic"], e["seed"])
        a = have.get(key)
        name = "{} {} seed {}".format(*key)
        if a is None:
            out.append(f"{name}: not run")
            continue
        first = next((i for i, (x, y) in enumerate(zip(e["ticks"], a["ticks"])) if x != y), None)
        if first is not None:
            what = "command" if e["ticks"][first][0] != a["ticks"][first][0] else "plans / policy outputs"
            out.append(f"{name}: tick {first} differs ({what}: {e['ticks'][first]} -> {a['ticks'][first]})")
        elif len(e["ticks"]) != len(a["ticks"]):
            out.append(f"{name}: {len(e['ticks'])} ticks recorded, {len(a['ticks'])} now")
        elif e["result"] != a["result"]:
            keys = [k for k in e["result"] if e["result"][k] != a["result"].get(k)]
            out.append(f"{name}: the result differs in {', '.join(keys)}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="merge_golden_trace", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", type=Path, metavar="JSON", help="record the trace of the code as it is now")
    mode.add_argument("--check", type=Path, metavar="JSON", help="re-run and compare with a recorded trace")
    args = ap.parse_args(argv)
    if args.check:
        try:
            expected = json.loads(args.check.read_text())
        except (OSError, ValueError) as e:
            print(f"merge_golden_trace: cannot read {args.check}: {e}", file=sys.stderr)
            return 2
        eps = expected.get("episodes", [])
        actual = record(sorted({e["agent"] for e in eps}, key=AGENTS.index),
                        list(dict.fromkeys(e["traffic"] for e in eps)), list(dict.fromkeys(e["seed"] for e in eps)))
        diff = differences(expected, actual)
        for line in diff:
            print(line)
        n = len(eps)
        print(f"{n - len(diff)} of {n} episodes identical to {args.check}")
        return 1 if diff else 0
    trace = record()
    args.write.parent.mkdir(parents=True, exist_ok=True)
    args.write.write_text(json.dumps(trace, separators=(",", ":")) + "\n")
    print(f"wrote {args.write}: {len(trace['episodes'])} episodes, "
          f"{sum(len(e['ticks']) for e in trace['episodes'])} ticks")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
