"""What the live view costs the lockstep graph: the combined graph's tick round trip (consecutive /clock messages,
merge_offline.bench.graph_tick_periods) without the live view, with it and no client, and with a Foxglove client
(merge_live_view.client) watching every channel including the scene; the three alternated ``--rounds`` times in one
run, so the machine's drift falls on all alike. Prints median and p99 of each and the ratios to "off".

    source scripts/env.sh && python scripts/bench_live_view.py [--episodes 5] [--rounds 3] [--json docs/bench_live_view.json]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

VARIANTS = ("off", "idle", "watched")   # no live view; live view, no client; a client watching every channel


def run_variant(variant: str, model_dir, episodes: int) -> tuple[list[float], str, str]:
    from merge_live_view.client import free_port

    from .bench import graph_tick_periods
    port = free_port()
    extra = ["--live-view", str(port)] if variant != "off" else []
    client_out: dict = {}

    def client(env):
        # watches until the run ends (the bench stops it): the counts say what it received
        proc = subprocess.Popen([sys.executable, "-m", "merge_live_view.client", "--port", str(port), "--seconds",
                                 "3600"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        client_out["proc"] = proc
        return proc
    periods, summary = graph_tick_periods(model_dir, episodes, None, extra, alongside=client if variant == "watched"
                                          else None)
    received = client_out["proc"].stdout.read().strip() if "proc" in client_out else ""
    return periods, summary, received


def main(argv=None) -> int:
    from .agents import default_model_dir
    from .bench import pct
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=5, help="episodes per graph run (heavy, seeds 0..)")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of the three variants")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    model_dir = default_model_dir("heavy")
    ticks: dict[str, list[float]] = {v: [] for v in VARIANTS}
    summaries: dict[str, list[str]] = {v: [] for v in VARIANTS}
    received: list[str] = []
    for _ in range(a.rounds):
        for v in VARIANTS:
            periods, summary, got = run_variant(v, model_dir, a.episodes)
            ticks[v] += periods
            summaries[v].append(summary)
            if got:
                received.append(got)
    out = {v: pct(t) for v, t in ticks.items()}
    for v in VARIANTS:
        r = out[v]
        ratio = "" if v == "off" else (f"  (x{r['median_ms'] / out['off']['median_ms']:.3f} median, "
                                       f"x{r['p99_ms'] / out['off']['p99_ms']:.3f} p99 of off)")
        print(f"{v:8s} tick round trip over {r['n']} ticks: median {r['median_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms"
              f"{ratio}")
    print(f"the watching client received per run: {received[-1] if received else 'nothing'}")
    if any("fallback / rejected commands: 0 / 0" not in s for ss in summaries.values() for s in ss):
        print("a run had fallbacks or rejected commands:", json.dumps(summaries, indent=1))
    if a.json:
        from merge_world.provenance import provenance
        a.json.write_text(json.dumps({**provenance(), "episodes_per_run": a.episodes, "rounds": a.rounds,
                                      "tick_round_trip": out, "client_received": received,
                                      "summaries": summaries}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
