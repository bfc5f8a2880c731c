#!/usr/bin/env python3
"""What recording adds to the graph's tick, measured inside one graph run.

One long combined-agent graph run goes on without recording while this script starts the recorder (as
run_graph.py --record starts it: same node, parameters and priority) and stops it in alternate windows. Both arms
share the same node processes, CPU placement and episode mix; between separate graph runs the median tick moved
by +-1.5 ms (bench.py), more than the 5% target. The first ``--settle`` seconds after each start or stop (the
recorder's start-up and its closing of the file) are left out: the figure is the steady cost of recording.

    source scripts/env.sh && python scripts/bench_recording.py [--pairs 10] [--window 12] [--json PATH]

Prints the median tick with and without recording, the paired ratio per (off, on) window pair, its median and a
bootstrap 95% interval of the mean ratio (seeded), the CPU time the graph's processes and the recorder take per
tick (from /proc: far less noisy than wall time here), and how many world states each recording holds.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
WORLD_TOPIC = "/merge/world_state"


def world_states_in(path: Path) -> int:
    """World-state messages in a recording (from its summary): shows the recorder really recorded its window."""
    from mcap.reader import make_reader
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception as exc:  # noqa: BLE001 - reported, not fatal: the timing is still valid
        print(f"  {path.name}: unreadable ({exc})")
        return -1
    topic = {cid: ch.topic for cid, ch in summary.channels.items()}
    return sum(n for cid, n in summary.statistics.channel_message_counts.items() if topic[cid] == WORLD_TOPIC)


def cpu_seconds(pids) -> float:
    """user + system CPU time of the given processes (/proc, Linux); processes gone meanwhile count 0."""
    total = 0
    for pid in pids:
        try:
            fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])   # utime stime (fields after the name)
    return total / os.sysconf("SC_CLK_TCK")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=10, help="(off, on) window pairs")
    ap.add_argument("--window", type=float, default=12.0, help="seconds per window")
    ap.add_argument("--settle", type=float, default=3.0, help="seconds left out after each start / stop")
    ap.add_argument("--model", type=Path, default=ROOT / "models" / "heavy")
    ap.add_argument("--seed", type=int, default=0, help="graph scenario seed and bootstrap seed")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    import rclpy
    import yaml
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from run_graph import DEFAULT_RECORD_PRIORITY, lower_priority, node_command
    from soak import children

    graph = yaml.safe_load((ROOT / "config" / "graph.yaml").read_text())
    env = dict(os.environ, ROS_DOMAIN_ID=str(140 + os.getpid() % 40))
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    rclpy.init(args=[])
    node = rclpy.create_node("bench_recording_observer")
    arrivals: list[float] = []
    node.create_subscription(Clock, "/clock", lambda m: arrivals.append(time.perf_counter()),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    graph_proc = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", "combined", "--episodes", "100000",
         "--seed", str(a.seed), "--traffic", "heavy", "--no-record", "--param", f"ddpg_policy:model_dir:={a.model}"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    windows: list[tuple[str, float, float]] = []   # (arm, start, end)
    cpu: list[tuple[float, float, int]] = []        # per window: graph CPU s, recorder CPU s, ticks (after settle)
    recordings: list[Path] = []
    recorder = None
    tmp = Path(tempfile.mkdtemp(prefix="bench_recording_"))

    def spin_until(t_end: float) -> bool:
        while time.perf_counter() < t_end:
            if graph_proc.poll() is not None:
                return False
            rclpy.spin_once(node, timeout_sec=0.05)
        return True

    ok = True
    try:
        while not arrivals and graph_proc.poll() is None:   # the graph's first tick
            rclpy.spin_once(node, timeout_sec=0.1)
        for k in range(2 * a.pairs):
            arm = "off" if k % 2 == 0 else "on"
            if arm == "on":
                recordings.append(tmp / f"window{k}.mcap")
                recorder = subprocess.Popen(
                    node_command(graph, "recorder", [f"output:={recordings[-1]}", "traffic_model:=heavy",
                                                     f"seed:={a.seed}", "agent:=combined"]),
                    stdout=open(tmp / f"window{k}.log", "w"), stderr=subprocess.STDOUT,
                    preexec_fn=lower_priority(DEFAULT_RECORD_PRIORITY))
            start = time.perf_counter()
            ok = spin_until(start + a.settle)
            graph_pids = [graph_proc.pid] + children(graph_proc.pid)
            c0 = (cpu_seconds(graph_pids), cpu_seconds([recorder.pid]) if recorder else 0.0, len(arrivals))
            ok = ok and spin_until(start + a.window)
            windows.append((arm, start + a.settle, time.perf_counter()))
            c1 = (cpu_seconds(graph_pids), cpu_seconds([recorder.pid]) if recorder else 0.0, len(arrivals))
            cpu.append(tuple(y - x for x, y in zip(c0, c1)))
            if recorder is not None:
                recorder.send_signal(signal.SIGINT)
                recorder.wait(timeout=20)
                recorder = None
            if not ok:
                break
    finally:
        if recorder is not None:
            recorder.kill()
        if graph_proc.poll() is None:
            os.killpg(graph_proc.pid, signal.SIGINT)
            try:
                graph_proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(graph_proc.pid, signal.SIGKILL)
        node.destroy_node()
        rclpy.try_shutdown()
    if not ok:
        print(graph_proc.stdout.read()[-2000:])
        sys.exit("the graph stopped before the last window")

    t = np.array(arrivals)
    period_end, period = t[1:], np.diff(t) * 1e3
    med = {"off": [], "on": []}
    pooled = {"off": [], "on": []}
    for arm, lo, hi in windows:
        sel = period[(period_end >= lo) & (period_end <= hi)]
        med[arm].append(float(np.median(sel)))
        pooled[arm].append(sel)
    ratios = np.array(med["on"]) / np.array(med["off"])
    graph_cpu = {"off": [], "on": []}
    rec_cpu = []
    for (arm, _, _), (g, r, n) in zip(windows, cpu):
        graph_cpu[arm].append(1e3 * g / n)
        if arm == "on":
            rec_cpu.append(1e3 * r / n)
    cpu_ratios = np.array(graph_cpu["on"]) / np.array(graph_cpu["off"])
    rng = np.random.default_rng(a.seed)
    boot = [float(np.mean(rng.choice(ratios, ratios.size))) for _ in range(10000)]
    counts = [world_states_in(p) for p in recordings]
    res = {
        "pairs": int(ratios.size), "window_s": a.window, "settle_s": a.settle,
        "median_tick_off_ms": float(np.median(np.concatenate(pooled["off"]))),
        "median_tick_on_ms": float(np.median(np.concatenate(pooled["on"]))),
        "ticks_off": int(sum(p.size for p in pooled["off"])), "ticks_on": int(sum(p.size for p in pooled["on"])),
        "window_medians_off_ms": med["off"], "window_medians_on_ms": med["on"],
        "paired_ratios": ratios.tolist(), "overhead_median_of_pairs": float(np.median(ratios) - 1),
        "overhead_mean_ci95": [float(np.percentile(boot, 2.5) - 1), float(np.percentile(boot, 97.5) - 1)],
        "graph_cpu_ms_per_tick_off": graph_cpu["off"], "graph_cpu_ms_per_tick_on": graph_cpu["on"],
        "graph_cpu_overhead_median_of_pairs": float(np.median(cpu_ratios) - 1),
        "recorder_cpu_ms_per_tick": rec_cpu,
        "world_states_per_recording": counts, "bootstrap_seed": a.seed,
    }
    print(f"graph tick without recording: median {res['median_tick_off_ms']:.2f} ms over {res['ticks_off']} ticks; "
          f"recording: {res['median_tick_on_ms']:.2f} ms over {res['ticks_on']} ticks ({a.pairs} window pairs of "
          f"{a.window:g} s, first {a.settle:g} s of each left out)")
    print("paired ratios on/off: " + " ".join(f"{r:.3f}" for r in ratios))
    print(f"recording adds {100 * res['overhead_median_of_pairs']:+.1f}% (median of pairs), mean 95% interval "
          f"[{100 * res['overhead_mean_ci95'][0]:+.1f}%, {100 * res['overhead_mean_ci95'][1]:+.1f}%]")
    print(f"CPU of the graph's processes per tick: {np.median(graph_cpu['off']):.2f} ms without recording, "
          f"{np.median(graph_cpu['on']):.2f} ms with (median of pairs {100 * res['graph_cpu_overhead_median_of_pairs']:+.1f}%); "
          f"the recorder's own: {np.median(rec_cpu):.2f} ms per tick")
    print(f"world states in each recording: {counts}")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
