"""What recording adds to the graph's tick: the same episodes run with and without recording, compared tick by tick.

The tick time of a lockstep graph depends on what the planners see (heavy traffic with many cars costs more than an
empty road), and on this 2-core machine it drifts by more than the 5% target over tens of seconds. So the two arms
run the *same* episodes: one long combined-agent graph (merge_run, the bridge started with episodes:=0 so that
this script chooses every episode through /merge/reset) with its recorder where merge_run --record puts it (in
the supervisor's process; --record-in process: a process of its own, started as merge_run starts it, same
parameters and priority). With --compare-process a second recorder in its own process (namespace /compare, with
--compare-param's overrides) records in a third arm of every seed. For each pair this script runs episode seed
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


def recorded_episodes(path: Path) -> tuple[dict[int, int], dict[str, int]]:
    """episode_id -> world states recorded, and the recorder's count of lost messages per topic."""
    from merge_interfaces.msg import WorldState
    from merge_recorder.mcap_io import load_recording
    from rclpy.serialization import deserialize_message
    rec = load_recording(path)
    out: dict[int, int] = {}
    for m in rec.on(WORLD_TOPIC):
        e = deserialize_message(m.data, WorldState).episode_id
        out[e] = out.get(e, 0) + 1
    return out, json.loads(rec.metadata.get("recorder", {}).get("lost_messages", "{}"))


def measure(pairs: int = 60, traffic: str = "heavy", model: Path | None = None, seed: int = 0, warmup: int = 2,
            settle: float = 0.3, a_a: bool = False, priority: str | None = None,
            recorder_params: tuple[str, ...] = (), compare_params: tuple[str, ...] = (), record_in: str = "supervisor",
            compare: bool = False) -> dict:
    """Run the paired-episode comparison (see the module doc) and return its figures. ``a_a``: the recorder stays
    paused in both arms, so the "overhead" is the design's noise floor on this machine. ``priority``: the recorder's
    (merge_run --record-priority; default merge_run's), ``recorder_params``: "name:=value" overrides of its
    parameters. ``record_in``: the graph node in whose process the first recorder runs (merge_run --record-in,
    whose default for the combined agent is the supervisor; its CPU is then the graph's), "" for its own process.
    ``compare`` (or ``compare_params``): a second recorder in its own process (namespace /compare) with these
    overrides on top, and a third arm per seed in which it records instead: two recorder designs measured against
    the same paused episodes."""
    import rclpy
    from merge_interfaces.msg import EpisodeResult, WorldState
    from merge_interfaces.srv import ResetEpisode
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_srvs.srv import Trigger
    from merge_world.config import share_file

    from .description import load_graph
    from .processes import node_command, priority_preexec
    from .recording import DEFAULT_PRIORITY
    priority = priority or DEFAULT_PRIORITY

    model = model or share_file("ddpg_policy", "models/" + traffic)   # the shipped policy
    graph = load_graph()
    from merge_world.ros_io import claim_domain_id
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID") or str(claim_domain_id()))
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
    tmp = Path(tempfile.mkdtemp(prefix="bench_recording_"))
    # recorder "on" (/recorder) and, with compare_params, "on_b" (/compare/recorder); each arm records with one
    recorder_arms = {"on": ("/recorder", list(recorder_params))}
    if compare or compare_params:
        recorder_arms["on_b"] = ("/compare/recorder", list(recorder_params) + list(compare_params))
    files = {arm: tmp / f"paired_{arm}.mcap" for arm in recorder_arms}
    recording = (["--record", str(files["on"]), "--record-in", record_in, "--markers", "none",
                  *[a for p in recorder_params for a in ("--param", f"recorder:{p}")]] if record_in else
                 ["--no-record"])
    graph_proc = subprocess.Popen(
        [sys.executable, "-m", "merge_launch.run", "--agent", "combined", "--episodes", "1000000",
         "--traffic", traffic, *recording, "--param", f"ddpg_policy:model_dir:={model}",
         "--param", "sumo_bridge:episodes:=0"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    recorders, services = {}, {}   # recorder processes (not an embedded one); every recorder's pause/resume
    for arm, (name, params) in recorder_arms.items():
        services[arm] = (node.create_client(Trigger, f"{name}/pause"), node.create_client(Trigger, f"{name}/resume"))
        if arm == "on" and record_in:
            continue
        remaps = ["__ns:=/compare"] if name.startswith("/compare/") else []
        recorders[arm] = subprocess.Popen(
            node_command(graph, "recorder", [f"output:={files[arm]}", f"traffic_model:={traffic}", f"seed:={seed}",
                                             "agent:=combined", *params], remaps),
            stdout=open(tmp / f"recorder_{arm}.log", "w"), stderr=subprocess.STDOUT,
            preexec_fn=priority_preexec(priority), env=env)

    def spin_until(pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            if graph_proc.poll() is not None or any(r.poll() is not None for r in recorders.values()):
                raise SystemExit("the graph or a recorder stopped; see log/graph/ and " + str(tmp))
            rclpy.spin_once(node, timeout_sec=0.02)
        return pred()

    def call(cli, req):
        if not spin_until(cli.service_is_ready, 30.0):
            raise SystemExit(f"{cli.srv_name} is not served")
        fut = cli.call_async(req)
        if not spin_until(fut.done, 10.0):
            raise SystemExit(f"{cli.srv_name} did not answer")
        return fut.result()

    def recorders_cpu() -> dict[str, float]:
        return {arm: tree_cpu_s(r.pid) for arm, r in recorders.items()}

    rng = np.random.default_rng(seed)
    done = []   # per seed: {arm: {...}} for "off", "on" (and "on_b")
    order = []
    recorded_ids: dict[str, list[int]] = {arm: [] for arm in services}
    active = set(services)   # recorders not paused
    try:
        # the recorders, the planners and the supervisor subscribed (and this script)
        if not spin_until(lambda: node.count_subscribers(WORLD_TOPIC) >= len(graph.agents["combined"]) + 1
                          + len(services) and node.count_publishers("/merge/jerk_command") > 0, 60.0):
            raise SystemExit("the graph did not come up")
        n_graph = node.count_subscribers(WORLD_TOPIC) - len(services)   # without any recorder

        def record_with(arm: str | None) -> None:
            """Pause every recorder but ``arm``'s, resume that one; wait until the subscriptions show it."""
            changed = False
            for other in sorted(active - {arm}):
                r = call(services[other][0], Trigger.Request())
                if not r.success:
                    raise SystemExit(f"{other} recorder: {r.message}")
                active.discard(other)
                changed = True
            if arm is not None and arm not in active:
                r = call(services[arm][1], Trigger.Request())
                if not r.success:
                    raise SystemExit(f"{arm} recorder: {r.message}")
                active.add(arm)
                changed = True
            target = n_graph + len(active)
            if not spin_until(lambda: node.count_subscribers(WORLD_TOPIC) == target, 10.0):
                raise SystemExit("the recorders' subscriptions did not (dis)appear")
            if changed:
                time.sleep(settle)   # matching of every topic, and the pause's last write

        for arm in services:   # first-call costs of each recorder (and of the graph)
            record_with(arm)
            for k in range(warmup):
                eid = call(reset, ResetEpisode.Request(traffic_model=traffic, seed=seed + pairs + k)).episode_id
                if not spin_until(lambda: eid in finished, 120.0):
                    raise SystemExit(f"warm-up episode {eid} did not finish")
                recorded_ids[arm].append(eid)
        cpu_start = recorders_cpu()
        arm_names = ["off"] + list(services)
        for p in range(pairs):
            episode_seed = seed + p
            arms = [arm_names[i] for i in rng.permutation(len(arm_names))]
            order.append(arms[0] if len(arms) == 2 else "".join(a[-1] for a in arms))
            pair = {}
            for arm in arms:
                rec_arm = None if arm == "off" or a_a else arm
                record_with(rec_arm)
                cpu0, rec0 = tree_cpu_s(graph_proc.pid), recorders_cpu()
                r = call(reset, ResetEpisode.Request(traffic_model=traffic, seed=episode_seed))
                if not r.success:
                    raise SystemExit(f"reset: {r.message}")
                eid = r.episode_id
                if not spin_until(lambda: eid in finished, 120.0):
                    raise SystemExit(f"episode {eid} (seed {episode_seed}) did not finish")
                spin_until(lambda: False, 0.1)   # the result can overtake the last world states (other topic)
                ticks = sorted(arrivals.pop(eid, []))
                t = np.array([x for _, x in ticks])
                rec1 = recorders_cpu()
                pair[arm] = {"episode_id": eid, "ticks": [k for k, _ in ticks], "periods_ms": np.diff(t) * 1e3,
                             "graph_cpu_s": tree_cpu_s(graph_proc.pid) - cpu0,
                             "recorder_cpu_s": sum(rec1[a] - rec0[a] for a in rec1),
                             "recording_recorder_cpu_s": rec1[rec_arm] - rec0[rec_arm] if rec_arm in rec1 else 0.0}
                if rec_arm is not None:
                    recorded_ids[rec_arm].append(eid)
            lengths = {arm: len(pair[arm]["ticks"]) for arm in pair}
            if any(pair[arm]["ticks"] != pair["off"]["ticks"] for arm in pair):
                raise SystemExit(f"seed {episode_seed}: the runs had different ticks ({lengths}): not the same "
                                 "episode")
            done.append(pair)
        cpu_end = recorders_cpu()
        recorder_cpu = sum(cpu_end[a] - cpu_start[a] for a in cpu_end)   # the whole comparison, pauses too
    finally:
        for r in recorders.values():
            if r.poll() is None:
                r.send_signal(signal.SIGINT)
        for r in recorders.values():
            try:
                r.wait(timeout=30)
            except subprocess.TimeoutExpired:
                r.kill()
        if graph_proc.poll() is None:
            os.killpg(graph_proc.pid, signal.SIGINT)
            try:
                graph_proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(graph_proc.pid, signal.SIGKILL)
        node.destroy_node()
        rclpy.try_shutdown()

    boot_rng = np.random.default_rng(seed)
    off = np.concatenate([p["off"]["periods_ms"] for p in done])
    res = {
        "design": "paired episodes: each seed run once recording and once with the recorder paused" if not a_a else
                  "A/A: paired episodes, the recorder paused in both arms (the noise floor)",
        "recorder_priority": priority, "recorder_params": list(recorder_params), "record_in": record_in,
        "traffic": traffic, "pairs": len(done), "first_seed": seed, "first_arm": order,
        "ticks_per_arm": int(off.size),
        "median_tick_off_ms": float(np.median(off)), "p99_tick_off_ms": float(np.percentile(off, 99)),
        "graph_cpu_ms_per_tick_off": 1e3 * sum(p["off"]["graph_cpu_s"] for p in done) / off.size,
        "recorder_cpu_ms_per_tick_paused": 1e3 * sum(p["off"]["recorder_cpu_s"] for p in done) / off.size,
        **arm_figures(done, "on", boot_rng),
        "bootstrap_seed": seed,
    }
    res["recorder_cpu_s_outside_episodes"] = recorder_cpu - sum(p[a]["recorder_cpu_s"] for p in done for a in p)
    read = {arm: recorded_episodes(path) for arm, path in files.items()}
    in_files = {arm: r[0] for arm, r in read.items()}
    all_ids = {p[a]["episode_id"] for p in done for a in p} | {e for ids in recorded_ids.values() for e in ids}
    check = {arm: {"recorded": recorded_ids[arm],
                   "missing": [e for e in recorded_ids[arm] if in_files[arm].get(e, 0) == 0],
                   "leaked": sorted(e for e in all_ids - set(recorded_ids[arm]) if in_files[arm].get(e, 0) > 0)}
             for arm in files}
    res.update(recorded_episodes=len(check["on"]["recorded"]), recorded_episodes_missing=check["on"]["missing"],
               paused_episodes_in_file=check["on"]["leaked"], lost_messages=read["on"][1])
    if "on_b" in recorder_arms:
        b = arm_figures(done, "on_b", boot_rng)
        ratio = np.array([p["on_b"]["periods_ms"].sum() / p["on"]["periods_ms"].sum() for p in done])
        res["compare"] = {
            "recorder_params": list(recorder_params) + list(compare_params), "record_in": "", **b,
            "episode_time_b_over_a_median_of_pairs": float(np.median(ratio) - 1),
            "episode_time_b_over_a_median_ci95": bootstrap_ci(ratio, np.median, boot_rng),
            "recorded_episodes": len(check["on_b"]["recorded"]),
            "recorded_episodes_missing": check["on_b"]["missing"],
            "paused_episodes_in_file": check["on_b"]["leaked"], "lost_messages": read["on_b"][1]}
    return res


def bootstrap_ci(x: np.ndarray, stat, rng) -> list[float]:
    """95% bootstrap interval of ``stat`` of the ratios ``x``, as overheads (ratio - 1)."""
    boot = [float(stat(rng.choice(x, x.size))) for _ in range(10000)]
    return [float(np.percentile(boot, 2.5) - 1), float(np.percentile(boot, 97.5) - 1)]


def arm_figures(done: list[dict], arm: str, rng) -> dict:
    """What recording in ``arm`` adds against the paused runs of the same seeds: wall time (per-pair ratios of the
    episode time and of the tick median) and CPU (the graph's processes and the recorders', from /proc). CPU is far
    less noisy than wall time on this machine (a pair's runs of one episode differ by up to +-40% in wall time)."""
    total_ratio = np.array([p[arm]["periods_ms"].sum() / p["off"]["periods_ms"].sum() for p in done])
    median_ratio = np.array([np.median(p[arm]["periods_ms"]) / np.median(p["off"]["periods_ms"]) for p in done])
    on = np.concatenate([p[arm]["periods_ms"] for p in done])
    graph_on = sum(p[arm]["graph_cpu_s"] for p in done)
    graph_off = sum(p["off"]["graph_cpu_s"] for p in done)
    # the recorders while one records an episode (its last take lands within the 0.1 s after the result)
    rec_on = sum(p[arm]["recorder_cpu_s"] for p in done)
    rec_off = sum(p["off"]["recorder_cpu_s"] for p in done)
    return {
        "median_tick_on_ms": float(np.median(on)), "p99_tick_on_ms": float(np.percentile(on, 99)),
        "episode_time_ratios": total_ratio.tolist(),
        "overhead_episode_time_median_of_pairs": float(np.median(total_ratio) - 1),
        "overhead_episode_time_mean_ci95": bootstrap_ci(total_ratio, np.mean, rng),
        "overhead_episode_time_median_ci95": bootstrap_ci(total_ratio, np.median, rng),
        "tick_median_ratios": median_ratio.tolist(),
        "overhead_tick_median_median_of_pairs": float(np.median(median_ratio) - 1),
        "overhead_tick_median_mean_ci95": bootstrap_ci(median_ratio, np.mean, rng),
        "overhead_tick_median_median_ci95": bootstrap_ci(median_ratio, np.median, rng),
        "graph_cpu_ms_per_tick_on": 1e3 * graph_on / on.size,
        "recorder_cpu_ms_per_tick_recording": 1e3 * rec_on / on.size,
        "overhead_cpu": (graph_on + rec_on - graph_off - rec_off) / graph_off,
        # against no recorder at all: the recording recorder's whole CPU (its idle share too), the paused ones' none
        "overhead_cpu_vs_no_recorder": (graph_on + sum(p[arm]["recording_recorder_cpu_s"] for p in done)
                                        - graph_off) / graph_off,
        "graph_cpu_ratios": [p[arm]["graph_cpu_s"] / p["off"]["graph_cpu_s"] for p in done],
    }


def report(res: dict) -> str:
    """The figures of :func:`measure` as the lines this script prints."""
    pct = lambda x: f"{100 * x:+.1f}%"  # noqa: E731

    def arm_lines(f: dict, label: str) -> list[str]:
        return [
            f"{label}: median tick {res['median_tick_off_ms']:.2f} ms paused, {f['median_tick_on_ms']:.2f} ms "
            f"recording (p99 {res['p99_tick_off_ms']:.1f} / {f['p99_tick_on_ms']:.1f} ms)",
            f"  episode time, recording / paused: median of pairs {pct(f['overhead_episode_time_median_of_pairs'])} "
            f"[{pct(f['overhead_episode_time_median_ci95'][0])}, {pct(f['overhead_episode_time_median_ci95'][1])}]",
            f"  tick median, recording / paused: median of pairs {pct(f['overhead_tick_median_median_of_pairs'])} "
            f"[{pct(f['overhead_tick_median_median_ci95'][0])}, {pct(f['overhead_tick_median_median_ci95'][1])}] "
            f"(bootstrap 95% intervals of the median of pairs)",
            f"  CPU a tick: graph {res['graph_cpu_ms_per_tick_off']:.2f} ms paused, {f['graph_cpu_ms_per_tick_on']:.2f}"
            f" ms recording; recorder {f['recorder_cpu_ms_per_tick_recording']:.2f} ms recording, "
            f"{res['recorder_cpu_ms_per_tick_paused']:.2f} ms paused: recording adds {pct(f['overhead_cpu'])} to the "
            f"graph's CPU against a paused recorder, {pct(f['overhead_cpu_vs_no_recorder'])} against none",
            f"  recording: {f['recorded_episodes'] - len(f['recorded_episodes_missing'])} of {f['recorded_episodes']} "
            f"recorded episodes in the file, {len(f['paused_episodes_in_file'])} others; messages lost "
            f"{sum(f['lost_messages'].values())} {f['lost_messages'] or ''}"]
    lines = [res["design"]] if res["design"].startswith("A/A") else []
    lines.append(f"{res['pairs']} episode seeds ({res['traffic']}, {res['first_seed']}.."
                 f"{res['first_seed'] + res['pairs'] - 1}), {res['ticks_per_arm']} ticks per arm; recorder priority "
                 f"{res['recorder_priority']}; {res['recorder_cpu_s_outside_episodes']:.1f} s of recorder CPU outside "
                 "the episodes (pauses, resumes)")
    lines += arm_lines(res, "recorder " + (" ".join(res["recorder_params"]) or "(defaults)")
                       + (f" in {res['record_in']}'s process" if res["record_in"] else ""))
    if "compare" in res:
        c = res["compare"]
        lines += arm_lines(c, "recorder " + (" ".join(c["recorder_params"]) or "(defaults)") + " in its own process")
        lines.append(f"  episode time, this recorder / the first: median of pairs "
                     f"{pct(c['episode_time_b_over_a_median_of_pairs'])} "
                     f"[{pct(c['episode_time_b_over_a_median_ci95'][0])}, "
                     f"{pct(c['episode_time_b_over_a_median_ci95'][1])}]")
    return "\n".join(lines)


def main(argv=None) -> int:
    from .recording import record_priority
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
                    help="the recorder's CPU priority (default: merge_run --record's)")
    ap.add_argument("--recorder-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="override one of the recorder's parameters (repeatable)")
    ap.add_argument("--compare-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a second recorder with this override (repeatable) records in a third arm of every seed")
    ap.add_argument("--record-in", default="supervisor", metavar="NODE|process",
                    help="the graph node in whose process the recorder runs (merge_run --record-in; default "
                         "supervisor, merge_run's for the combined agent), or process: its own")
    ap.add_argument("--compare-process", action="store_true",
                    help="a second recorder in its own process (with --compare-param's overrides) records in a "
                         "third arm of every seed")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    bad = [p for p in a.recorder_param + a.compare_param if ":=" not in p]
    if bad:
        ap.error(f"--recorder-param and --compare-param expect NAME:=VALUE, got {', '.join(bad)}")
    res = measure(a.pairs, a.traffic, a.model, a.seed, a.warmup, a.settle, a.a_a, a.record_priority,
                  tuple(a.recorder_param), tuple(a.compare_param), "" if a.record_in == "process" else a.record_in,
                  a.compare_process)
    print(report(res))
    if a.json:
        from merge_world.provenance import provenance
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({**provenance(), **res}, indent=2))
    arms = [res] + ([res["compare"]] if "compare" in res else [])
    return 1 if any(f["recorded_episodes_missing"] or f["paused_episodes_in_file"] or f["lost_messages"]
                    for f in arms) else 0


if __name__ == "__main__":
    sys.exit(main())
