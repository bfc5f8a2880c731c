"""What the traffic switch senses, per traffic model: the estimate's speed and headway (merge_world.traffic_sensing)
at a few ticks of each episode, and the policy it chooses there, with ST driving (validation seeds; the switch's
tolerances are chosen on this output, so the test range is refused).

    merge_sense_traffic [--episodes 20] [--seed 10500000] [--ticks 0,5,20] [--json J] [--markdown M]

Every traffic model of sumo_bridge's traffic_models.yaml, traffic_models_idm.yaml and traffic_models_unseen.yaml.
Per model and tick: the 5th, 50th and 95th percentile across episodes of the sensed speed and headway, the fewest
headways any episode had seen, and the share of episodes in which each policy (or none) was chosen.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from merge_world.cli import at_least



def sense(traffic: list[str], episodes: int, seed: int, ticks: list[int]) -> dict:
    from merge_offline.agents import STAgent, default_switch
    from sumo_bridge.simulation import MergeSimulation
    sim, agent, switch = MergeSimulation(), STAgent(), default_switch().switch
    out = {}
    try:
        for t in traffic:
            per_tick = {k: [] for k in ticks}
            for s in range(seed, seed + episodes):
                sim.reset(t, s)
                snap, last = sim.observation, None
                switch.reset()
                while True:
                    chosen = switch.observe(snap)
                    last = (switch.estimate.speed, switch.estimate.headway, len(switch.estimate.headways), chosen)
                    if snap.tick in per_tick:
                        per_tick[snap.tick].append(last)
                    res = sim.step(agent.act(snap))
                    snap = res.observation
                    if res.done:
                        break
                for k in ticks:   # an episode that ended before tick k counts with its last state
                    if len(per_tick[k]) < s - seed + 1:
                        per_tick[k].append(last)
            out[t] = {str(k): summary(v) for k, v in per_tick.items()}
    finally:
        sim.close()
    return out


def summary(samples: list[tuple]) -> dict:
    speed = np.array([x[0] for x in samples], dtype=float)
    headway = np.array([x[1] for x in samples], dtype=float)
    chosen: dict = {}
    for x in samples:
        chosen[x[3] or "none"] = chosen.get(x[3] or "none", 0) + 1 / len(samples)
    pct = (lambda a: [round(float(v), 3) for v in np.nanpercentile(a, [5, 50, 95])] if np.isfinite(a).any()
           else [None] * 3)
    return {"speed_p5_p50_p95": pct(speed), "headway_p5_p50_p95": pct(headway),
            "fewest_headways": int(min(x[2] for x in samples)), "chosen": dict(sorted(chosen.items()))}


def markdown(result: dict) -> str:
    lines = ["| traffic | tick | speed (m/s) p5 / p50 / p95 | headway (s) p5 / p50 / p95 | fewest headways | chosen |",
             "|---|---:|---|---|---:|---|"]
    for t, by_tick in result["traffic"].items():
        for k, s in by_tick.items():
            fmt = (lambda v: " / ".join("-" if x is None else f"{x:.2f}" for x in v))
            lines.append(f"| {t} | {k} | {fmt(s['speed_p5_p50_p95'])} | {fmt(s['headway_p5_p50_p95'])} | "
                         f"{s['fewest_headways']} | " + ", ".join(f"{n} {100 * v:.0f}%" for n, v in s["chosen"].items())
                         + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    from merge_world.seeds import guard_test_range
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=at_least(1), default=20)
    ap.add_argument("--seed", type=at_least(0), default=10_500_000)
    ap.add_argument("--ticks", default="0,5,20", help="comma-separated ticks at which the estimate is reported")
    ap.add_argument("--traffic", default=None, help="comma-separated traffic models (default: every one)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path)
    a = ap.parse_args(argv)
    guard_test_range("sense_traffic", a.seed, a.episodes, decides=True)   # the tolerances are chosen on it
    try:
        ticks = sorted({int(x) for x in a.ticks.split(",") if x.strip()})
        if not ticks or ticks[0] < 0:
            raise ValueError
    except ValueError:
        ap.error(f"--ticks: expected comma-separated ticks >= 0, got {a.ticks!r}")
    from merge_offline.traffic_catalog import select_traffic
    from merge_world.config import ConfigError
    from merge_world.provenance import provenance
    made = provenance(sys.argv if argv is None else ["merge_sense_traffic", *argv])
    try:
        traffic = select_traffic(a.traffic)
    except ConfigError as exc:
        print(f"sense_traffic: {exc}", file=sys.stderr)
        return 2
    result = {"provenance": made, "episodes": a.episodes, "seed": a.seed, "ticks": ticks,
              "traffic": sense(traffic, a.episodes, a.seed, ticks)}
    text = markdown(result)
    print(text)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(result, indent=1) + "\n")
    if a.markdown:
        a.markdown.parent.mkdir(parents=True, exist_ok=True)
        a.markdown.write_text(f"<!-- written by {made['command']}, {made['date']}, {made['code_revision']} -->\n"
                              f"{a.episodes} episodes per traffic model, seeds {a.seed}..{a.seed + a.episodes - 1}, "
                              f"ST driving.\n\n{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
