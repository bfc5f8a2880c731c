#!/usr/bin/env python3
"""What recording adds to the graph's tick: the same episodes run with and without recording, compared tick by tick.

The tick time of a lockstep graph depends on what the planners see (heavy traffic with many cars costs more than an
empty road), and on this 2-core machine it drifts by more than the 5% target over tens of seconds. So the two arms
run the *same* episodes: one long combined-agent graph (run_graph.py, no recording of its own, the bridge started
with episodes:=0 so that this script chooses every episode through /merge/reset) and one recorder process, started
as run_graph.py --record starts it (same node, parameters and priority). For each pair this script runs episode seed
s twice, once with the recorder paused (``~/pause``: it unsubscribes everything, so the graph pays nothing for it)
and once recording (``~/resume``), in an order drawn from ``--seed``. The lockstep graph is deterministic, so both
runs have the same ticks with the same cars; a tick's time is the wall time between the world states of two
consecutive ticks, measured by this script's subscriber (present in both arms).

    source scripts/env.sh && python scripts/bench_recording.py [--pairs 60] [--traffic heavy] [--json PATH]

Prints the median tick with and without recording, the per-pair ratio of total episode time (recording / not), its
median with a bootstrap 95% interval (seeded; the JSON also has the mean's), the same for the tick-median ratio, and how many world
states the recording holds (every 'on' episode must be in it, none of the 'off' ones). Also CPU: the graph's
processes' CPU per tick in each arm (from /proc), the recorder's in each arm, and what recording adds to the graph's
CPU: ((graph + recorder) recording - (graph + recorder) paused) / graph paused, over the episodes (pausing and
resuming, a cost of this design and not of recording, is reported apart). Wall time on this shared
2-core machine varies by tens of percent between two runs of one episode; CPU time does not.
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


def tree_cpu_s(root: int) -> float:
    """CPU seconds (user + system) used so far by process ``root`` and its live descendants, from /proc."""
    procs = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:   # exited meanwhile
                continue
            f = stat[stat.rindex(")") + 2:].split()   # fields from the 3rd (state) on
            procs[int(d)] = (int(f[1]), int(f[11]) + int(f[12]))
    tree, grew = {root}, True
    while grew:
        more = {pid for pid, (ppid, _) in procs.items() if ppid in tree} - tree
        tree |= more
        grew = bool(more)
    return sum(procs[pid][1] for pid in tree if pid in procs) / os.sysconf("SC_CLK_TCK")


def recorded_episodes(path: Path) -> dict[int, int]:
    """episode_id -> world states recorded."""
    from merge_interfaces.msg import WorldState
    from merge_recorder.mcap_io import load_recording
    from rclpy.serialization import deserialize_message
    out: dict[int, int] = {}
    for m in load_recording(path).on(WORLD_TOPIC):
        e = deserialize_message(m.data, WorldState).episode_id
        out[e] = out.get(e, 0) + 1
    return out


def measure(pairs: int = 60, traffic: str = "heavy", model: Path | None = None, seed: int = 0, warmup: int = 2,
            settle: float = 0.3, a_a: bool = False, priority: str | None = None,
            recorder_params: tuple[str, ...] = ()) -> dict:
    """Run the paired-episode comparison (see the module doc) and return its figures. ``a_a``: the recorder stays
    paused in both arms, so the "overhead" is the design's noise floor on this machine. ``priority``: the recorder's
    (run_graph.py --record-priority; default run_graph's), ``recorder_params``: "name:=value" overrides of its
    parameters."""
    import rclpy
    import yaml
    from merge_interfaces.msg import EpisodeResult, WorldState
    from merge_interfaces.srv import ResetEpisode
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_srvs.srv import Trigger
    from run_graph import DEFAULT_RECORD_PRIORITY, lower_priority, node_command
    priority = priority or DEFAULT_RECORD_PRIORITY

    model = model or ROOT / "models" / traffic
    graph = yaml.safe_load((ROOT / "config" / "graph.yaml").read_text())
    env = dict(os.environ, ROS_DOMAIN_ID=str(140 + os.getpid() % 40))
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    rclpy.init(args=[])
    node = rclpy.create_node("bench_recording_observer")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    arrivals: dict[int, list[tuple[int, float]]] = {}      # episode_id -> [(tick, arrival)]
    finished: set[int] = set()
    node.create_subscription(WorldState, WORLD_TOPIC,
                             lambda m: arrivals.setdefault(m.episode_id, []).append((m.tick, time.perf_counter())),
                             qos)
    node.create_subscription(EpisodeResult, "/merge/episode_result", lambda m: finished.add(m.episode_id), qos)
    reset = node.create_client(ResetEpisode, "/merge/reset")
    pause = node.create_client(Trigger, "/recorder/pause")
    resume = node.create_client(Trigger, "/recorder/resume")
    tmp = Path(tempfile.mkdtemp(prefix="bench_recording_"))
    recording = tmp / "paired.mcap"
    graph_proc = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", "combined", "--episodes", "1000000",
         "--traffic", traffic, "--no-record", "--param", f"ddpg_policy:model_dir:={model}",
         "--param", "sumo_bridge:episodes:=0"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    recorder = subprocess.Popen(
        node_command(graph, "recorder", [f"output:={recording}", f"traffic_model:={traffic}", f"seed:={seed}",
                                         "agent:=combined", *recorder_params]),
        stdout=open(tmp / "recorder.log", "w"), stderr=subprocess.STDOUT,
        preexec_fn=lower_priority(priority), env=env)

    def spin_until(pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            if graph_proc.poll() is not None or recorder.poll() is not None:
                raise SystemExit("the graph or the recorder stopped; see log/graph/ and " + str(tmp))
            rclpy.spin_once(node, timeout_sec=0.02)
        return pred()

    def call(cli, req):
        if not spin_until(cli.service_is_ready, 30.0):
            raise SystemExit(f"{cli.srv_name} is not served")
        fut = cli.call_async(req)
        if not spin_until(fut.done, 10.0):
            raise SystemExit(f"{cli.srv_name} did not answer")
        return fut.result()

    rng = np.random.default_rng(seed)
    done = []   # per seed: {"on": {...}, "off": {...}}
    order = []
    recorded_ids: list[int] = []
    off_ids: list[int] = []
    try:
        # the recorder, the planners and the supervisor subscribed (and this script)
        if not spin_until(lambda: node.count_subscribers(WORLD_TOPIC) >= len(graph["agents"]["combined"]) + 2
                          and node.count_publishers("/merge/jerk_command") > 0, 60.0):
            raise SystemExit("the graph did not come up")
        recording_now = True
        n_on = node.count_subscribers(WORLD_TOPIC)
        for k in range(warmup):
            eid = call(reset, ResetEpisode.Request(traffic_model=traffic, seed=seed + pairs + k)).episode_id
            if not spin_until(lambda: eid in finished, 120.0):
                raise SystemExit(f"warm-up episode {eid} did not finish")
            recorded_ids.append(eid)
        recorder_cpu0 = tree_cpu_s(recorder.pid)
        for p in range(pairs):
            episode_seed = seed + p
            arms = ("on", "off") if rng.random() < 0.5 else ("off", "on")
            order.append(arms[0])
            pair = {}
            for arm in arms:
                want = arm == "on" and not a_a
                if want != recording_now:
                    r = call(resume if want else pause, Trigger.Request())
                    if not r.success:
                        raise SystemExit(f"recorder: {r.message}")
                    recording_now = want
                    target = n_on if want else n_on - 1
                    if not spin_until(lambda: node.count_subscribers(WORLD_TOPIC) == target, 10.0):
                        raise SystemExit("the recorder's subscriptions did not (dis)appear")
                    time.sleep(settle)   # matching of every topic, and the pause's last write
                cpu0, rec0 = tree_cpu_s(graph_proc.pid), tree_cpu_s(recorder.pid)
                r = call(reset, ResetEpisode.Request(traffic_model=traffic, seed=episode_seed))
                if not r.success:
                    raise SystemExit(f"reset: {r.message}")
                eid = r.episode_id
                if not spin_until(lambda: eid in finished, 120.0):
                    raise SystemExit(f"episode {eid} (seed {episode_seed}) did not finish")
                spin_until(lambda: False, 0.1)   # the result can overtake the last world states (other topic)
                ticks = sorted(arrivals.pop(eid, []))
                t = np.array([x for _, x in ticks])
                pair[arm] = {"episode_id": eid, "ticks": [k for k, _ in ticks], "periods_ms": np.diff(t) * 1e3,
                             "graph_cpu_s": tree_cpu_s(graph_proc.pid) - cpu0,
                             "recorder_cpu_s": tree_cpu_s(recorder.pid) - rec0}
                (recorded_ids if want else off_ids).append(eid)
            if pair["on"]["ticks"] != pair["off"]["ticks"]:
                raise SystemExit(f"seed {episode_seed}: the two runs had different ticks ({len(pair['on']['ticks'])} vs "
                                 f"{len(pair['off']['ticks'])}): not the same episode")
            done.append(pair)
        recorder_cpu = tree_cpu_s(recorder.pid) - recorder_cpu0   # the whole comparison, pauses and resumes too
    finally:
        if recorder.poll() is None:
            recorder.send_signal(signal.SIGINT)
            try:
                recorder.wait(timeout=30)
            except subprocess.TimeoutExpired:
                recorder.kill()
        if graph_proc.poll() is None:
            os.killpg(graph_proc.pid, signal.SIGINT)
            try:
                graph_proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(graph_proc.pid, signal.SIGKILL)
        node.destroy_node()
        rclpy.try_shutdown()

    total_ratio = np.array([p["on"]["periods_ms"].sum() / p["off"]["periods_ms"].sum() for p in done])
    median_ratio = np.array([np.median(p["on"]["periods_ms"]) / np.median(p["off"]["periods_ms"]) for p in done])
    boot_rng = np.random.default_rng(seed)

    def ci(x, stat=np.mean):
        boot = [float(stat(boot_rng.choice(x, x.size))) for _ in range(10000)]
        return [float(np.percentile(boot, 2.5) - 1), float(np.percentile(boot, 97.5) - 1)]

    # CPU: far less noisy than wall time on this machine (a pair's two runs of one episode differ by up to +-40% in
    # wall time); the graph's own CPU (the recorder's subscriptions cost its publishers) and the recorder's
    graph_on = sum(p["on"]["graph_cpu_s"] for p in done)
    graph_off = sum(p["off"]["graph_cpu_s"] for p in done)
    # the recorder while it records an episode (its last take lands within the 0.1 s after the result), and what
    # it spends outside the episodes: pausing, resuming (DDS matching of its readers) and idling while paused
    rec_on = sum(p["on"]["recorder_cpu_s"] for p in done)
    rec_off = sum(p["off"]["recorder_cpu_s"] for p in done)
    on = np.concatenate([p["on"]["periods_ms"] for p in done])
    off = np.concatenate([p["off"]["periods_ms"] for p in done])
    in_file = recorded_episodes(recording)
    missing = [e for e in recorded_ids if in_file.get(e, 0) == 0]
    leaked = [e for e in off_ids if in_file.get(e, 0) > 0]
    res = {
        "design": "paired episodes: each seed run once recording and once with the recorder paused" if not a_a else
                  "A/A: paired episodes, the recorder paused in both arms (the noise floor)",
        "recorder_priority": priority, "recorder_params": list(recorder_params),
        "traffic": traffic, "pairs": len(done), "first_seed": seed, "first_arm": order,
        "ticks_per_arm": int(on.size),
        "median_tick_off_ms": float(np.median(off)), "median_tick_on_ms": float(np.median(on)),
        "p99_tick_off_ms": float(np.percentile(off, 99)), "p99_tick_on_ms": float(np.percentile(on, 99)),
        "episode_time_ratios": total_ratio.tolist(),
        "overhead_episode_time_median_of_pairs": float(np.median(total_ratio) - 1),
        "overhead_episode_time_mean_ci95": ci(total_ratio),
        "overhead_episode_time_median_ci95": ci(total_ratio, np.median),
        "tick_median_ratios": median_ratio.tolist(),
        "overhead_tick_median_median_of_pairs": float(np.median(median_ratio) - 1),
        "overhead_tick_median_mean_ci95": ci(median_ratio),
        "overhead_tick_median_median_ci95": ci(median_ratio, np.median),
        "graph_cpu_ms_per_tick_off": 1e3 * graph_off / off.size, "graph_cpu_ms_per_tick_on": 1e3 * graph_on / on.size,
        "recorder_cpu_ms_per_tick_recording": 1e3 * rec_on / on.size,
        "recorder_cpu_ms_per_tick_paused": 1e3 * rec_off / off.size,
        "recorder_cpu_s_outside_episodes": recorder_cpu - rec_on - rec_off,
        "overhead_cpu": (graph_on + rec_on - graph_off - rec_off) / graph_off,
        "graph_cpu_ratios": [p["on"]["graph_cpu_s"] / p["off"]["graph_cpu_s"] for p in done],
        "recorded_episodes": len(recorded_ids), "recorded_episodes_missing": missing,
        "paused_episodes_in_file": leaked, "bootstrap_seed": seed,
    }
    return res


def report(res: dict) -> str:
    """The figures of :func:`measure` as the lines this script prints."""
    pct = lambda x: f"{100 * x:+.1f}%"  # noqa: E731
    return "\n".join(([res["design"]] if res["design"].startswith("A/A") else []) + [
        f"{res['pairs']} episode pairs ({res['traffic']}, seeds {res['first_seed']}..{res['first_seed'] + res['pairs'] - 1}), "
        f"{res['ticks_per_arm']} ticks per arm: median tick {res['median_tick_off_ms']:.2f} ms paused, "
        f"{res['median_tick_on_ms']:.2f} ms recording (p99 {res['p99_tick_off_ms']:.1f} / {res['p99_tick_on_ms']:.1f} ms)",
        f"episode time, recording / paused: median of pairs {pct(res['overhead_episode_time_median_of_pairs'])} "
        f"[{pct(res['overhead_episode_time_median_ci95'][0])}, {pct(res['overhead_episode_time_median_ci95'][1])}]",
        f"tick median, recording / paused: median of pairs {pct(res['overhead_tick_median_median_of_pairs'])} "
        f"[{pct(res['overhead_tick_median_median_ci95'][0])}, {pct(res['overhead_tick_median_median_ci95'][1])}] "
        f"(bootstrap 95% intervals of the median of pairs)",
        f"CPU a tick: graph {res['graph_cpu_ms_per_tick_off']:.2f} ms paused, {res['graph_cpu_ms_per_tick_on']:.2f} ms "
        f"recording; recorder {res['recorder_cpu_ms_per_tick_recording']:.2f} ms recording, "
        f"{res['recorder_cpu_ms_per_tick_paused']:.2f} ms paused: recording adds {pct(res['overhead_cpu'])} to the "
        f"graph's CPU (and {res['recorder_cpu_s_outside_episodes']:.1f} s of recorder CPU outside the episodes: "
        f"pauses, resumes)",
        f"recording: {res['recorded_episodes'] - len(res['recorded_episodes_missing'])} of {res['recorded_episodes']} "
        f"recorded episodes in the file, {len(res['paused_episodes_in_file'])} paused ones"])


def main() -> int:
    from run_graph import record_priority
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=60, help="episode seeds, each run once per arm")
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--model", type=Path, default=None, help="DDPG artefact folder (default models/<traffic>)")
    ap.add_argument("--seed", type=int, default=0, help="first episode seed; also orders the arms and the bootstrap")
    ap.add_argument("--warmup", type=int, default=2, help="episodes run first, not counted (first-call costs)")
    ap.add_argument("--settle", type=float, default=0.3, help="s after a pause/resume is seen, before the episode")
    ap.add_argument("--a-a", action="store_true",
                    help="A/A run: the recorder paused in both arms; what the design reports when nothing differs")
    ap.add_argument("--record-priority", type=record_priority, default=None, metavar="idle|nice:N|normal",
                    help="the recorder's CPU priority (default: run_graph.py --record's)")
    ap.add_argument("--recorder-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="override one of the recorder's parameters (repeatable)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    bad = [p for p in a.recorder_param if ":=" not in p]
    if bad:
        ap.error(f"--recorder-param expects NAME:=VALUE, got {', '.join(bad)}")
    res = measure(a.pairs, a.traffic, a.model, a.seed, a.warmup, a.settle, a.a_a, a.record_priority,
                  tuple(a.recorder_param))
    print(report(res))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(res, indent=2))
    return 1 if res["recorded_episodes_missing"] or res["paused_episodes_in_file"] else 0


if __name__ == "__main__":
    sys.exit(main())
