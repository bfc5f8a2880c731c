"""Soak test: many episodes through the full, recorded graph, watching memory, processes and shared memory.

    source scripts/env.sh
    python scripts/soak.py                        # 1000 episodes of the product (scripts/run.sh's agent), heavy traffic
    python scripts/soak.py --episodes 100 --json runs/soak.json

Checks, each printed PASS/FAIL with its figure:
  - resident memory of every node process grows <= --max-growth (10%) from the first sample after --warmup of the
    episodes to the last sample (RSS read from /proc every --sample-period s);
  - no process of the graph outlives the run, and no new FastDDS shared-memory segment (/dev/shm) is left behind;
  - every episode is accounted for: the runner got N results, and the recording holds N episode results whose
    outcome and metrics, recomputed from the recorded world states (merge_recording_metrics), agree.
Exit code 0 when every check passed.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from merge_world.cli import at_least
from merge_world.progress import progress, write_above

PAGE_KB = os.sysconf("SC_PAGE_SIZE") / 1024


def children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc/*/stat parent ids)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, frontier = [], [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        frontier += kids
    return out


def rss_and_name(pid: int) -> tuple[float, str] | None:
    try:
        rss_kb = int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE_KB
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except (OSError, IndexError, ValueError):
        return None
    exe = next((Path(c.decode()).name for c in cmd if c.endswith((b"_node", b"/recording_container"))),
               Path(cmd[0].decode()).name)
    return rss_kb / 1024, exe


def shm_segments() -> set[str]:
    shm = Path("/dev/shm")
    return {p.name for p in shm.iterdir() if p.name.startswith(("fastrtps", "fast_datasharing", "sem.fastrtps"))} \
        if shm.is_dir() else set()


def episodes_logged(log: Path) -> int:
    """Episodes the runner has finished: its one line per episode ("episode   3  seed ...")."""
    return sum(1 for ln in log.read_text().splitlines() if ln.startswith("episode "))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=at_least(1), default=1000)
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--agent", default="product", help="an agent of the graph description (default: the product)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--warmup", type=float, default=0.1, help="share of the episodes before the first RSS baseline")
    ap.add_argument("--max-growth", type=float, default=0.10)
    ap.add_argument("--sample-period", type=float, default=5.0)
    ap.add_argument("--out-dir", type=Path, help="keep the recording and results here (default: a temp folder)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if not 0.0 <= a.warmup < 1.0:
        ap.error(f"--warmup is a share of the episodes, in [0, 1): got {a.warmup}")
    out_dir = a.out_dir or Path(tempfile.mkdtemp(prefix="soak-"))
    out_dir.mkdir(parents=True, exist_ok=True)
    rec, results = out_dir / "soak.mcap", out_dir / "soak_results.json"
    shm_before = shm_segments()
    t0 = time.monotonic()
    log = out_dir / "run_graph.log"
    runner = subprocess.Popen([sys.executable, "-m", "merge_launch.run", "--agent", a.agent,
                               "--traffic", a.traffic, "--episodes", str(a.episodes), "--seed", str(a.seed),
                               "--record", str(rec), "--json", str(results)],
                              stdout=open(log, "w"), stderr=subprocess.STDOUT)
    samples: list[dict] = []     # {"t", "episodes", "rss": {name: MB}}
    pids: set[int] = set()
    next_sample = time.monotonic()
    # episodes counted from the runner's log at each sample: the bar moves every --sample-period s
    bar = progress(total=a.episodes, desc=f"soak {a.agent} on {a.traffic}")
    while runner.poll() is None:
        if time.monotonic() >= next_sample:
            episodes_done = episodes_logged(log)
            bar.update(min(episodes_done, a.episodes) - bar.n)
            next_sample += a.sample_period
            rss = {}
            for pid in children(runner.pid):
                info = rss_and_name(pid)
                if info and info[1].endswith(("_node", "recording_container")):   # a node's process
                    pids.add(pid)
                    rss[f"{info[1]}[{pid}]"] = info[0]
            samples.append({"t": time.monotonic() - t0, "episodes": episodes_done, "rss": rss})
            if len(samples) % 12 == 1:
                write_above(f"[soak] {time.monotonic() - t0:7.0f} s  {episodes_done} episodes  "
                            f"RSS {sum(rss.values()):.0f} MB over {len(rss)} nodes")
        time.sleep(0.2)
    wall = time.monotonic() - t0
    bar.update(min(episodes_logged(log), a.episodes) - bar.n)   # the episodes since the last sample
    bar.close()
    if runner.returncode == 2:   # merge_run refused its arguments (an unknown agent or traffic model): say why
        last = (log.read_text().strip().splitlines() or ["(no output)"])[-1]
        print(f"soak: merge_run refused the run (exit 2): {last}", file=sys.stderr)
        return 2
    time.sleep(2.0)   # let the processes' shared memory be unlinked

    checks = []
    # baseline after the warm-up (at least one episode done: every node loaded); last: the newest sample in which
    # every baseline process was still up (not the shutdown)
    base = next((s for s in samples if s["episodes"] >= max(1, a.warmup * a.episodes) and s["rss"]), None)
    last = next((s for s in reversed(samples) if base and set(base["rss"]) <= set(s["rss"])), None)
    growth = {}
    if base and last:
        for name, mb in base["rss"].items():
            if name in last["rss"]:
                growth[name] = last["rss"][name] / mb - 1.0
    worst = max(growth.values(), default=float("nan"))
    checks.append(("rss growth", bool(growth) and worst <= a.max_growth,
                   f"worst {100 * worst:+.1f}% ({max(growth, key=growth.get) if growth else '-'}) from episode "
                   f"{base['episodes'] if base else '-'} to {last['episodes'] if last else '-'}"))
    alive = [p for p in pids if Path(f"/proc/{p}").exists()]
    checks.append(("no leaked processes", not alive, f"{len(alive)} of {len(pids)} node processes still alive"))
    leaked = sorted(shm_segments() - shm_before)
    checks.append(("no leaked shared memory", not leaked, f"{len(leaked)} new /dev/shm segments {leaked[:5]}"))
    run_json = json.loads(results.read_text()) if results.is_file() else {}
    got = run_json.get("episodes", [])
    checks.append(("runner got every result", len(got) == a.episodes, f"{len(got)} / {a.episodes} results"))
    rm = subprocess.run([sys.executable, "-m", "merge_recorder.recording_metrics", str(rec),
                         "--json", str(out_dir / "recording_metrics.json")], capture_output=True, text=True)
    tail = rm.stdout.strip().splitlines()[-1:] or [rm.stderr.strip()[-300:]]
    recorded = json.loads((out_dir / "recording_metrics.json").read_text()) if rm.returncode in (0, 1) and \
        (out_dir / "recording_metrics.json").is_file() else {}
    n_rec = len(recorded.get("episodes", [])) if isinstance(recorded, dict) else 0
    checks.append(("every episode recorded and its metrics recomputed", rm.returncode == 0 and n_rec == a.episodes,
                   f"{n_rec} episodes in the recording; {tail[0]}"))
    print(f"soak: {a.episodes} episodes ({a.agent}, {a.traffic}) in {wall:.0f} s; recording "
          f"{rec.stat().st_size / 1e6 if rec.is_file() else 0:.1f} MB in {out_dir}")
    for name, ok, detail in checks:
        print(f"  {'PASS' if ok else 'FAIL'}  {name}: {detail}")
    if a.json:
        from merge_world.provenance import provenance
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({**provenance(), "episodes": a.episodes, "agent": a.agent, "traffic": a.traffic,
                                      "seed": a.seed, "wall_s": wall, "checks": [
                                          {"name": n, "pass": ok, "detail": d} for n, ok, d in checks],
                                      "rss_growth": growth, "graph_summary": run_json.get("summary"),
                                      "samples": samples}, indent=2))
    return 0 if all(ok for _, ok, _ in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
