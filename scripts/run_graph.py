#!/usr/bin/env python3
"""Run the merge node graph: the bridge and an agent's nodes as processes, N lockstep episodes, a summary table.

Used by scripts/run.sh (which sets up the environment first). Ctrl-C stops every node cleanly and still prints
the summary of the episodes finished so far.

Fault injection (scripts/faults.py runs the standard cases; ticks count /clock messages over the whole run):
    --fault kill:ddpg_policy@20        SIGKILL the node at run tick 20 (stop: SIGINT; restart: start it again)
    --fault restart:ddpg_policy@60
    --relay ddpg_policy:out:/merge/rl_plan:drop=0.3,delay=0.02,jitter=0.01,seed=1
        the node's topic goes through a fault_relay node that drops / delays messages ("out": what the node
        publishes; "in": what it receives). The relay's type is looked up from the topic's known types.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
import yaml
from merge_interfaces.msg import EpisodeResult
from merge_recorder.recorder_node import DEFAULT_TOPICS
from rosgraph_msgs.msg import Clock
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy

ROOT = Path(__file__).resolve().parent.parent
OUTCOME = {1: "merged", 2: "crashed", 3: "timed_out"}
# the graph's topics and their types: the recorder's list (merge_recorder.recorder_node.DEFAULT_TOPICS)
TOPIC_TYPES = dict(spec.split(":", 1) for spec in DEFAULT_TOPICS)
FAULT_ACTIONS = ("kill", "stop", "restart")
DEFAULT_RECORD_PRIORITY = "nice:10"   # idle measured no cheaper here, and a saturated machine starves it (README)


def at_least(low: int):
    """An argparse type: an integer >= low, else a usage error naming the value."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value
    return parse


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def parse_args(argv=None) -> argparse.Namespace:
    graph = yaml.safe_load((ROOT / "config" / "graph.yaml").read_text())
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--traffic", default="heavy", help="traffic model (config/traffic_models.yaml)")
    ap.add_argument("--episodes", type=at_least(1), default=3)
    ap.add_argument("--seed", type=at_least(0), default=0, help="episode k uses seed + k")
    ap.add_argument("--agent", default=graph["default_agent"], choices=sorted(graph["agents"]))
    ap.add_argument("--deadline", type=positive_float, default=0.5, help="bridge command deadline, s (wall)")
    ap.add_argument("--json", type=Path, help="write the per-episode results and summary here")
    ap.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                    help="extra parameter override for one node, e.g. sumo_bridge:fallback:=hold")
    ap.add_argument("--timeout", type=float, default=0.0, help="give up after this many wall seconds (0: none)")
    rec = ap.add_mutually_exclusive_group()
    rec.add_argument("--record", nargs="?", const="", default="", metavar="PATH",  # recording (merge_recorder)
                     help="record every topic into PATH (default, with no PATH: runs/recordings/<timestamp>.mcap) "
                          "with the `recording` nodes of config/graph.yaml; on by default")
    rec.add_argument("--no-record", dest="record", action="store_const", const=None, help="do not record")
    ap.add_argument("--record-priority", default=DEFAULT_RECORD_PRIORITY, metavar="idle|nice:N|normal",
                    type=record_priority,
                    help="CPU priority of recording nodes in their own processes: nice:N (default nice:10), idle "
                         "(SCHED_IDLE: only CPU time nothing else wants; measured costlier here, and a saturated "
                         "machine starves the recorder and loses the recording), or normal (as the graph)")
    ap.add_argument("--record-in", default="auto", metavar="auto|process|NODE",
                    help="where the recorder runs: inside NODE's process (recording_container; NODE needs a "
                         "node_class in config/graph.yaml), sharing its DDS participant, so no recorder process is "
                         "woken per message; auto (default): the agent's first such node (the supervisor), else its "
                         "own process; process: its own process, at --record-priority")
    ap.add_argument("--markers", choices=("offline", "live", "none"), default="offline",
                    help="Foxglove scene markers (/merge/markers) in the recording: offline (default) draws them "
                         "from the recorded world states and plans once the file is closed, at no cost to the "
                         "graph; live runs the scene_markers node beside the graph (about 2 ms of CPU a tick)")
    ap.add_argument("--fault", action="append", default=[], metavar="ACTION:NODE@TICK",
                    help="kill|stop|restart a node of the graph at a run tick (repeatable)")
    ap.add_argument("--relay", action="append", default=[], metavar="NODE:in|out:TOPIC:k=v,...",
                    help="route a node's topic through a lossy/delaying fault_relay (drop, delay, jitter, seed)")
    args = ap.parse_args(argv)
    args.graph = graph
    hosts = [n for n in graph["agents"][args.agent] if graph["nodes"][n].get("node_class")]
    if args.record_in in ("auto", "process"):   # with faults, a separate recorder records the faulty nodes' end
        args.record_in = hosts[0] if args.record_in == "auto" and hosts and not args.fault else ""
    elif args.record_in:
        if args.record_in not in graph["agents"][args.agent]:
            ap.error(f"--record-in {args.record_in}: not a node of agent {args.agent} "
                     f"({', '.join(graph['agents'][args.agent])})")
        if not graph["nodes"][args.record_in].get("node_class"):
            ap.error(f"--record-in {args.record_in}: config/graph.yaml gives it no node_class to host the recorder")
    for spec in args.param:
        node, _, rest = spec.partition(":")
        if node not in graph["nodes"] or ":=" not in rest or rest.startswith(":="):
            ap.error(f"--param {spec!r}: expected NODE:NAME:=VALUE with NODE one of {', '.join(sorted(graph['nodes']))}")
    args.faults = [parse_fault(f, ap) for f in args.fault]
    args.relays = [parse_relay(r, ap) for r in args.relay]
    return args


def parse_fault(spec: str, ap) -> dict:
    action, _, rest = spec.partition(":")
    node, _, tick = rest.partition("@")
    if action not in FAULT_ACTIONS or not node or not tick.isdigit():
        ap.error(f"--fault {spec!r}: expected ACTION:NODE@TICK with ACTION one of {', '.join(FAULT_ACTIONS)}")
    return {"action": action, "node": node, "tick": int(tick), "done_at": None}


def parse_relay(spec: str, ap) -> dict:
    parts = spec.split(":", 3)
    if len(parts) < 3 or parts[1] not in ("in", "out") or parts[2] not in TOPIC_TYPES:
        ap.error(f"--relay {spec!r}: expected NODE:in|out:TOPIC[:k=v,...] with TOPIC one of {', '.join(TOPIC_TYPES)}")
    keys = {"drop": "drop_fraction", "delay": "delay", "jitter": "delay_jitter", "seed": "seed"}
    params = {}
    for kv in (parts[3].split(",") if len(parts) > 3 and parts[3] else []):
        k, _, v = kv.partition("=")
        if k not in keys:
            ap.error(f"--relay {spec!r}: unknown key {k!r} (known: {', '.join(keys)})")
        params[keys[k]] = v
    return {"node": parts[0], "direction": parts[1], "topic": parts[2], "params": params}


def executable(package: str, name: str) -> Path:
    """A package's node executable, found as ros2 run finds it: <prefix>/lib/<package>/<name> (ament index)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        exe = Path(get_package_prefix(package)) / "lib" / package / name
    except PackageNotFoundError:
        sys.exit(f"package {package} is not installed (run scripts/setup.sh, source install/setup.bash)")
    if not exe.exists():
        sys.exit(f"{package}: executable {exe} not built (run scripts/setup.sh)")
    return exe


def node_command(graph: dict, name: str, overrides: list[str], remaps: list[str] = ()) -> list[str]:
    from merge_world.config import ConfigError, resolve_path
    spec = graph["nodes"][name]
    cmd = [str(executable(spec["package"], spec["executable"])), "--ros-args"]
    if spec.get("params"):
        try:
            params = resolve_path(spec["params"], f"config/graph.yaml: nodes.{name}.params")
        except ConfigError as exc:
            sys.exit(str(exc))
        cmd += ["--params-file", str(params)]
    for o in list(spec.get("overrides", [])) + overrides:
        cmd += ["-p", o]
    for r in remaps:
        cmd += ["-r", r]
    return cmd


def parameter_overrides(graph: dict, params: list[str]) -> dict[str, list[str]]:
    """--param NODE:NAME:=VALUE options -> overrides per node. The st_planner's go to every supervisor node too
    (terminal_planner_overrides), so that its in-process terminal planner plans as the st_planner node does."""
    extra: dict[str, list[str]] = {}
    for p in params:
        node, _, rest = p.partition(":")
        if node not in graph["nodes"] or ":=" not in rest:
            sys.exit(f"--param {p!r}: expected NODE:NAME:=VALUE with NODE one of {', '.join(sorted(graph['nodes']))}")
        extra.setdefault(node, []).append(rest)
    forwarded = extra.get("st_planner", [])
    if forwarded:
        for name, spec in graph["nodes"].items():
            if spec.get("package") == "merge_supervisor":
                extra.setdefault(name, []).append("terminal_planner_overrides:=" + json.dumps(forwarded))
    return extra


def container_command(graph: dict, name: str, recorder_params: list[str], overrides: list[str],
                      remaps: list[str] = ()) -> list[str]:
    """Node ``name`` and the recorder in one process: recording_container HOST_CLASS recorder params --ros-args
    <the node's own ROS arguments>."""
    exe = executable("merge_recorder", "recording_container")
    host = node_command(graph, name, overrides, remaps)
    return [str(exe), graph["nodes"][name]["node_class"], *recorder_params, *host[1:]]


def relay_commands(args) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """(remaps per graph node, command per relay process) for the --relay options."""
    remaps: dict[str, list[str]] = {}
    relays: dict[str, list[str]] = {}
    for i, r in enumerate(args.relays):
        side = r["topic"] + ("/raw" if r["direction"] == "out" else "/faulty")
        remaps.setdefault(r["node"], []).append(f"{r['topic']}:={side}")
        src, dst = (side, r["topic"]) if r["direction"] == "out" else (r["topic"], side)
        params = [f"input_topic:={src}", f"output_topic:={dst}", f"type:={TOPIC_TYPES[r['topic']]}"] + \
            [f"{k}:={v}" for k, v in r["params"].items()]
        relays[f"relay_{i}"] = node_command(args.graph, "fault_relay", params, [f"__node:=fault_relay_{i}"])
    return remaps, relays


# ------------------------------------------------------------------ recording (merge_recorder; --record)
def record_priority(text: str) -> str:
    if text in ("idle", "normal") or (text.startswith("nice:") and text[5:].lstrip("-").isdigit()):
        return text
    raise argparse.ArgumentTypeError(f"expected idle, nice:N or normal, got {text!r}")


def die_with_launcher() -> None:
    """preexec_fn of every node process: the kernel sends it SIGTERM when this launcher dies, even by kill -9
    (prctl PR_SET_PDEATHSIG), so no node outlives the run."""
    import ctypes
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # 1 = PR_SET_PDEATHSIG


def lower_priority(priority: str):
    """A preexec_fn: the node dies with the launcher, at a lower CPU priority for recording nodes (nice:N, idle)."""
    def preexec() -> None:
        die_with_launcher()
        if priority == "idle":
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        elif priority.startswith("nice:"):
            os.nice(int(priority[5:]))
    return preexec


def start_process(cmd: list[str], log: Path, priority: str = "normal") -> subprocess.Popen:
    """A node process of the graph, its output in ``log``."""
    return subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT, preexec_fn=lower_priority(priority))


def log_tail(log: Path, lines: int = 12) -> str:
    """The last lines of a node's log, indented, for the console."""
    try:
        text = log.read_text(errors="replace").splitlines()[-lines:]
    except OSError as exc:
        return f"    (cannot read {log}: {exc})"
    return "\n".join("    " + line for line in text)


def recording_nodes(args) -> list[str]:
    if args.record is None:
        return []
    return list(args.graph.get("recording", ["recorder"])) + (["scene_markers"] if args.markers == "live" else [])


def start_recording(args, n_agents: int, log_dir: Path, extra: dict,
                    procs: dict) -> tuple[Path | None, list[str]]:
    """Start the recording nodes before the graph. The bridge waits for min_subscribers, which counts them; the
    recorder subscribes the world state only once it sees the agents and the other recording nodes
    (wait_for_graph), so it has discovered every publisher of the graph before tick 0. Returns the recording's path
    and, with --record-in, the parameters of the recorder its host starts (container_command)."""
    names = recording_nodes(args)
    if not names:
        return None, []
    import datetime
    path = Path(args.record) if args.record else \
        ROOT / "runs" / "recordings" / (datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + ".mcap")
    path = path if path.is_absolute() else Path.cwd() / path
    problem = check_recording_writable(path)
    if problem:
        sys.exit(problem)
    run_info = [f"output:={path}", f"config_dir:={ROOT / 'config'}", f"traffic_model:={args.traffic}", f"seed:={args.seed}",
                f"episodes:={args.episodes}", f"agent:={args.agent}", f"wait_for_graph:={n_agents + len(names) - 1}"]
    in_host: list[str] = []
    for name in names:   # registered in ``procs`` at once, so that any later failure still stops them
        params = (run_info if args.graph["nodes"][name]["executable"] == "recorder_node" else []) + extra.get(name, [])
        if args.record_in and name == "recorder":
            in_host = params    # started with its host: container_command
            continue
        procs[name] = start_process(node_command(args.graph, name, params), log_dir / f"{name}.log", args.record_priority)
    where = f"the recorder in {args.record_in}'s process" if args.record_in else f"priority {args.record_priority}"
    print(f"recording to {path} ({', '.join(names)}, {where})", flush=True)
    return path, in_host


def stop_recording(markers: str, procs: dict, path: Path | None) -> None:
    """After the graph has stopped: SIGINT, the recorder drains and closes the file (summary, footer); then the
    offline scene markers are added to it (--markers offline)."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs.values():
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    if markers == "offline" and path is not None:
        from merge_recorder.mcap_io import RecordingError
        from merge_recorder.offline_markers import add_scene_markers
        try:
            done = add_scene_markers(path)
            print(f"scene markers: {done['added']} MarkerArrays added to {path} in "
                  f"{done['seconds']:.1f} s" + (f" ({done['reason']})" if done.get("reason") else ""), flush=True)
        except (RecordingError, OSError) as exc:
            print(f"scene markers not added (the recording is unchanged): {exc}", flush=True)


def recording_problem(path: Path, results: list[dict]) -> str | None:
    """Why the recording does not hold the run (truncated, unreadable, world states or results missing, messages
    the recorder counted as lost), or None."""
    from merge_recorder.mcap_io import RecordingError, load_recording
    try:
        rec = load_recording(path)
    except (RecordingError, OSError) as exc:
        return str(exc)
    counts = rec.counts()
    worlds, expected = counts.get("/merge/world_state", 0), sum(r["ticks"] for r in results)
    if worlds < expected:
        return f"{path} holds {worlds} of the run's {expected} world states"
    if counts.get("/merge/episode_result", 0) < len(results):
        return f"{path} holds {counts.get('/merge/episode_result', 0)} of the run's {len(results)} episode results"
    lost = {k: v for k, v in json.loads(rec.metadata.get("recorder", {}).get("lost_messages", "{}")).items() if v}
    if lost:
        return f"the recorder lost messages: {lost}"
    return None


def check_recording_writable(path: Path) -> str | None:
    """Why the recording cannot be written at ``path`` (checked before the graph starts), or None."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"):
            pass
    except OSError as exc:
        return f"cannot write the recording {path}: {exc.strerror or exc}"
    return None
# ------------------------------------------------------------------ end of recording


def apply_fault(f: dict, procs: dict, rec_procs: dict, commands: dict, down: set, log_dir: Path) -> None:
    table = rec_procs if f["node"] in rec_procs else procs
    proc = table.get(f["node"])
    if proc is None:
        raise SystemExit(f"--fault {f['action']}:{f['node']}: no such node in this graph ({', '.join(procs)})")
    if f["action"] in ("kill", "stop"):
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL if f["action"] == "kill" else signal.SIGINT)
            proc.wait(timeout=10)
        down.add(f["node"])
    else:  # restart: a fresh process with the node's original command
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=10)
        cmd = commands.get(f["node"]) or proc.args
        table[f["node"]] = start_process(cmd, log_dir / f"{f['node']}.restart.log")
        down.discard(f["node"])


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM: the same clean shutdown as Ctrl-C (no node is left behind)


def main(argv=None) -> int:
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    if "ROS_DOMAIN_ID" not in os.environ:   # a domain of its own, which no concurrent run holds
        from merge_world.ros_io import claim_domain_id
        os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one sample per tick: thread pools only add latency
    log_dir = ROOT / "log" / "graph"
    log_dir.mkdir(parents=True, exist_ok=True)
    extra = parameter_overrides(args.graph, args.param)
    names = ["sumo_bridge"] + list(args.graph["agents"][args.agent])
    procs: dict[str, subprocess.Popen] = {}
    recorders = sum(args.graph["nodes"][n]["executable"] == "recorder_node" for n in recording_nodes(args))
    bridge_params = [f"traffic_model:={args.traffic}", f"seed:={args.seed}", f"episodes:={args.episodes}",
                     f"command_deadline:={args.deadline}",
                     f"min_subscribers:={len(names) - 1 + len(recording_nodes(args))}",
                     # this script, which must see every episode's result, and the recorders (they subscribe to
                     # it too: counting only one reader, a recorder's could stand for this script's)
                     f"min_result_subscribers:={1 + recorders}"]
    results: list[dict] = []
    rclpy.init(args=[])  # our own argv is not ROS arguments
    node = rclpy.create_node("merge_run")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

    def on_result(msg: EpisodeResult) -> None:
        r = {"episode_id": msg.episode_id, "seed": msg.seed, "traffic_model": msg.traffic_model,
             "outcome": OUTCOME.get(msg.outcome, "unknown"), "ticks": msg.ticks, "time_to_merge": msg.time_to_merge,
             "mean_abs_jerk": msg.mean_abs_jerk, "min_gap": msg.min_gap, "max_highway_brake": msg.max_highway_brake,
             "initial_speed": msg.initial_speed, "fallback_commands": msg.fallback_commands,
             "rejected_commands": msg.rejected_commands, "degraded_commands": msg.degraded_commands,
             "degraded": msg.degraded}
        # what drove the ticks, as the bridge applied them (no separate monitor of the decisions that could miss
        # some): the supervisor's rule per commanded tick, the bridge's fallbacks counted in fallback_commands
        r["rules"] = {k: n for k, n in zip(msg.command_reasons, msg.command_reason_counts) if k != "bridge_fallback"}
        r["dropped_inputs"] = dict(zip(msg.dropped_input_reasons, msg.dropped_input_counts))   # the input guard's
        results.append(r)
        ttm = f"{r['time_to_merge']:6.1f}s" if r["outcome"] == "merged" else "     - "
        print(f"episode {len(results):3d}  seed {r['seed']:6d}  {r['outcome']:9s}  time to merge {ttm}  "
              f"mean|jerk| {r['mean_abs_jerk']:.3f}  closest gap {r['min_gap']:6.2f} m  "
              f"fallbacks {r['fallback_commands']}" + (f"  DEGRADED ({r['degraded_commands']} planner-fallback commands)"
                                                       if r["degraded"] else "")
              + (f"  dropped inputs {sum(r['dropped_inputs'].values())}" if r["dropped_inputs"] else ""), flush=True)

    node.create_subscription(EpisodeResult, "/merge/episode_result", on_result, qos)
    # run ticks (/clock) for the fault schedule, only when there is one: a Python callback and a pass of this loop
    # every tick cost about 0.1 of a core, taken from the graph on a 2-core machine
    ticks = [0]
    if args.faults:
        node.create_subscription(Clock, "/clock", lambda _m: ticks.__setitem__(0, ticks[0] + 1), qos)

    remaps, relay_cmds = relay_commands(args)
    commands: dict[str, list[str]] = {}
    down: set[str] = set()          # nodes a fault stopped (and not restarted)
    interrupted = False
    t0 = time.monotonic()
    rec_procs: dict[str, subprocess.Popen] = {}
    rec_path: Path | None = None
    try:
        rec_path, recorder_in_host = start_recording(args, len(names) - 1, log_dir, extra, rec_procs)
        for name, cmd in relay_cmds.items():
            procs[name] = start_process(cmd, log_dir / f"{name}.log")
        for name in names:
            overrides = (bridge_params if name == "sumo_bridge" else []) + extra.get(name, [])
            # commands: what a fault restarts; a restarted host comes back without the recorder (it would open
            # the recording afresh and lose what was written)
            commands[name] = node_command(args.graph, name, overrides, remaps.get(name, []))
            cmd = (container_command(args.graph, name, recorder_in_host, overrides, remaps.get(name, []))
                   if rec_path is not None and name == args.record_in else commands[name])
            procs[name] = start_process(cmd, log_dir / f"{name}.log")
        print(f"graph: {', '.join(names)} (ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, logs in {log_dir})",
              flush=True)
        while len(results) < args.episodes:
            rclpy.spin_once(node, timeout_sec=0.1)
            bridge = procs["sumo_bridge"]
            if bridge.poll() is not None:
                end = time.monotonic() + 1.0  # collect results still in flight
                while time.monotonic() < end and len(results) < args.episodes:
                    rclpy.spin_once(node, timeout_sec=0.05)
                if len(results) < args.episodes:
                    print(f"sumo_bridge exited with {bridge.returncode} after {len(results)} of {args.episodes} "
                          f"episodes; {log_dir / 'sumo_bridge.log'} ends:\n{log_tail(log_dir / 'sumo_bridge.log')}",
                          file=sys.stderr)
                break
            for f in args.faults:
                if f["done_at"] is None and ticks[0] >= f["tick"]:
                    apply_fault(f, procs, rec_procs, commands, down, log_dir)
                    f["done_at"] = ticks[0]
                    print(f"fault: {f['action']} {f['node']} at run tick {ticks[0]}", flush=True)
            dead = [n for n, p in procs.items() if n != "sumo_bridge" and n not in down and p.poll() is not None]
            if dead:
                for n in dead:
                    log = log_dir / f"{n}.log"
                    print(f"node {n} exited early with code {procs[n].returncode}; {log} ends:\n{log_tail(log)}",
                          file=sys.stderr)
                break
            if args.timeout and time.monotonic() - t0 > args.timeout:
                print("timeout", file=sys.stderr)
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
        print("\ninterrupted: stopping the graph", file=sys.stderr)
    finally:
        if len(results) == args.episodes and "sumo_bridge" in procs:
            try:   # the bridge ends itself after a short linger for its last result: not interrupted in it
                procs["sumo_bridge"].wait(timeout=4.0)
            except subprocess.TimeoutExpired:
                pass
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for name, p in procs.items():
            try:
                p.wait(timeout=10 if name == args.record_in else 5)   # a host drains and closes the recording
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        stop_recording(args.markers, rec_procs, rec_path)
        lost = recording_problem(rec_path, results) if rec_path is not None else None
        node.destroy_node()
        rclpy.try_shutdown()

    from sumo_bridge.metrics import format_summary, summarize
    summary = summarize(results)
    print(format_summary(summary, f"{args.agent} on {args.traffic}, seeds {args.seed}..{args.seed + args.episodes - 1}"))
    dropped: dict[str, int] = {}
    for r in results:
        for k, n in r["dropped_inputs"].items():
            dropped[k] = dropped.get(k, 0) + n
    summary["dropped_inputs"] = dropped
    if dropped:
        print("  dropped inputs   " + ", ".join(f"{k} {n}" for k, n in sorted(dropped.items())))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"agent": args.agent, "traffic": args.traffic, "seed": args.seed,
                                         "episodes": results, "summary": summary, "faults": args.faults,
                                         "relays": args.relays,
                                         "run_ticks": ticks[0] if args.faults else None}, indent=2))
    if interrupted:
        return 130
    if lost:
        print(f"recording lost: {lost}", file=sys.stderr)
    return 1 if len(results) < args.episodes else 3 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
