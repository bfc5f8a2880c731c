"""merge_run: the merge node graph as processes, N lockstep episodes, a summary table.

The bridge and an agent's nodes of the graph description, started from the install space (scripts/run.sh sets up
the environment first). Ctrl-C stops every node cleanly and still prints the summary of the episodes finished so
far. Recording (on by default), the live view, fault injection and relays are actions composed into the run:
    --fault kill:ddpg_policy@20        SIGKILL the node at run tick 20 (stop: SIGINT; restart: start it again)
    --fault restart:ddpg_policy@60
    --relay ddpg_policy:out:/merge/rl_plan:drop=0.3,delay=0.02,jitter=0.01,seed=1
        the node's topic goes through a fault_relay node that drops / delays messages ("out": what the node
        publishes; "in": what it receives). The relay's type is looked up from the topic's known types.
    --live-view [HOST:]PORT            serve the running graph to Foxglove (merge_live_view)
Exit code: 0 every episode ran; 1 a node died or the run ended early; 2 a usage or configuration error; 3 the
recording does not hold the run; 130 interrupted.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

from merge_world.cli import at_least, positive_float
from merge_world.config import ConfigError

from .description import DEFAULT_GRAPH, GraphDescription, load_graph
from .faults import Faults, Relays, parse_fault, parse_relay
from .launch import Run
from .live_view import DEFAULT_ADDRESS, LiveView, parse_address
from .processes import Processes, log_tail, priority_arg, priority_refused
from .recording import DEFAULT_PRIORITY, Recording, default_path, record_priority
from .results import ResultCollector, summary_of


def topic_types() -> dict[str, str]:
    """The graph's topics and their types: the recorder's list."""
    from merge_recorder.recorder_node import DEFAULT_TOPICS
    return dict(spec.split(":", 1) for spec in DEFAULT_TOPICS)


def parse_args(argv=None) -> argparse.Namespace:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--graph", default=DEFAULT_GRAPH)
    known, _ = pre.parse_known_args(argv)
    try:
        graph = load_graph(known.graph)
    except ConfigError as exc:
        print(f"merge_run: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--graph", default=DEFAULT_GRAPH, help="the graph description (package://PKG/PATH or a file; "
                                                           "default: merge_launch's config/graph.yaml)")
    ap.add_argument("--traffic", default="heavy", help="traffic model (sumo_bridge's config/traffic_models.yaml, or "
                                                       "one of --traffic-file)")
    ap.add_argument("--traffic-file", type=Path, help="your traffic models (the shipped file's format), added to the "
                                                      "shipped ones for the bridge")
    ap.add_argument("--episodes", type=at_least(1), default=3)
    ap.add_argument("--seed", type=at_least(0), default=0, help="episode k uses seed + k")
    ap.add_argument("--agent", default=graph.default_agent, choices=sorted(graph.agents))
    ap.add_argument("--deadline", type=positive_float, default=0.5, help="bridge command deadline, s (wall)")
    ap.add_argument("--json", type=Path, help="write the per-episode results and summary here")
    ap.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                    help="extra parameter override for one node, e.g. sumo_bridge:fallback:=hold")
    ap.add_argument("--timeout", type=float, default=0.0, help="give up after this many wall seconds (0: none)")
    rec = ap.add_mutually_exclusive_group()
    rec.add_argument("--record", nargs="?", const="", default="", metavar="PATH",
                     help="record every topic into PATH (default, with no PATH: runs/recordings/<timestamp>.mcap) "
                          "with the description's `recording` nodes; on by default")
    rec.add_argument("--no-record", dest="record", action="store_const", const=None, help="do not record")
    ap.add_argument("--record-priority", default=DEFAULT_PRIORITY, metavar="idle|nice:N|normal", type=record_priority,
                    help="CPU priority of recording nodes in their own processes: nice:N (default nice:10), idle "
                         "(SCHED_IDLE: only CPU time nothing else wants; measured costlier here, and a saturated "
                         "machine starves the recorder and loses the recording), or normal (as the graph)")
    ap.add_argument("--loop-priority", default="normal", type=priority_arg("normal", "nice:N", "fifo:N"),
                    metavar="normal|nice:N|fifo:N",
                    help="CPU priority of the bridge and the agent's nodes, the lockstep loop (kept when a fault "
                         "restarts one): normal (default: as the launcher), nice:N (relative to the launcher's), or "
                         "fifo:N (SCHED_FIFO at N in 1..99, the real-time class: no normal process on the machine "
                         "competes with the loop's nodes for the CPU, their start-up included; needs CAP_SYS_NICE or "
                         "`ulimit -r` >= N, checked before the graph starts). "
                         "A recorder inside a loop node (--record-in) shares its priority; the recorder in its own "
                         "process, relays and the live view stay at theirs")
    ap.add_argument("--record-in", default="auto", metavar="auto|process|NODE",
                    help="where the recorder runs: inside NODE's process (recording_container; NODE needs a "
                         "node_class in the description), sharing its DDS participant, so no recorder process is "
                         "woken per message; auto (default): the agent's first such node (the supervisor), else its "
                         "own process; process: its own process, at --record-priority")
    ap.add_argument("--markers", choices=("offline", "live", "none"), default="offline",
                    help="Foxglove scene markers (/merge/markers) in the recording: offline (default) draws them "
                         "from the recorded world states and plans once the file is closed, at no cost to the "
                         "graph; live runs the scene_markers node beside the graph (about 2 ms of CPU a tick)")
    ap.add_argument("--live-view", nargs="?", const=DEFAULT_ADDRESS, default=None, metavar="[HOST:]PORT",
                    help=f"serve the running graph to Foxglove (WebSocket) at HOST:PORT (default {DEFAULT_ADDRESS}: "
                         f"this machine only); the bridge does not wait for it, and its death does not stop the "
                         f"run; its parameters: --param live_view:NAME:=VALUE (docs/live_view.md)")
    ap.add_argument("--fault", action="append", default=[], metavar="ACTION:NODE@TICK",
                    help="kill|stop|restart a node of the graph at a run tick (repeatable)")
    ap.add_argument("--relay", action="append", default=[], metavar="NODE:in|out:TOPIC:k=v,...",
                    help="route a node's topic through a lossy/delaying fault_relay (drop, delay, jitter, seed)")
    args = ap.parse_args(argv)
    args.graph = graph
    agent_nodes = graph.agents[args.agent]
    hosts = [n for n in agent_nodes if graph.nodes[n].node_class]
    if args.record_in in ("auto", "process"):   # with faults, a separate recorder records the faulty nodes' end
        args.record_in = hosts[0] if args.record_in == "auto" and hosts and not args.fault else ""
    elif args.record_in not in agent_nodes:
        ap.error(f"--record-in {args.record_in}: not a node of agent {args.agent} ({', '.join(agent_nodes)})")
    elif not graph.nodes[args.record_in].node_class:
        ap.error(f"--record-in {args.record_in}: {Path(graph.source).name} gives it no node_class to host the "
                 f"recorder")
    try:
        args.overrides = parameter_overrides(graph, args.param)
        args.faults = [parse_fault(f) for f in args.fault]
        args.relays = [parse_relay(r, topic_types()) for r in args.relay]
        args.live_view = parse_address(args.live_view) if args.live_view is not None else None
        check_traffic(args)
    except ValueError as exc:
        ap.error(str(exc))
    return args


def check_traffic(args) -> None:
    """The traffic model must exist (in the shipped file or --traffic-file) before the graph starts; the nodes
    inherit --traffic-file through the environment (the bridge reads it)."""
    from sumo_bridge.scenario import export_traffic_file, load_traffic_models, traffic_model
    try:
        if args.traffic_file:
            export_traffic_file(args.traffic_file)   # the nodes inherit it
        traffic_model(args.traffic, load_traffic_models())
    except ConfigError as exc:
        raise ValueError(str(exc)) from None


def parameter_overrides(graph: GraphDescription, params: list[str]) -> dict[str, list[str]]:
    """--param NODE:NAME:=VALUE options -> overrides per node. The st_planner's go to every supervisor node too
    (terminal_planner_overrides), so that its in-process terminal planner plans as the st_planner node does."""
    extra: dict[str, list[str]] = {}
    for p in params:
        node, _, rest = p.partition(":")
        if node not in graph.nodes or ":=" not in rest or rest.startswith(":="):
            raise ValueError(f"--param {p!r}: expected NODE:NAME:=VALUE with NODE one of "
                             f"{', '.join(sorted(graph.nodes))}")
        extra.setdefault(node, []).append(rest)
    forwarded = extra.get("st_planner", [])
    if forwarded:
        for name, spec in graph.nodes.items():
            if spec.package == "merge_supervisor":
                extra.setdefault(name, []).append("terminal_planner_overrides:=" + json.dumps(forwarded))
    return extra


def actions_of(args) -> list:
    """The actions this run composes: recording, the live view, relays, faults."""
    actions = []
    if args.record is not None:
        path = Path(args.record) if args.record else default_path()
        actions.append(Recording(path if path.is_absolute() else Path.cwd() / path,
                                 {"traffic_model": args.traffic, "seed": args.seed, "episodes": args.episodes,
                                  "agent": args.agent},
                                 args.record_in, args.record_priority, args.markers == "live"))
    if args.live_view is not None:
        actions.append(LiveView(*args.live_view))
    if args.relays:
        actions.append(Relays(args.relays, topic_types()))
    if args.faults:
        actions.append(Faults(args.faults))
    return actions


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM: the same clean shutdown as Ctrl-C (no node is left behind)


def log_dir() -> Path:
    """Node logs: $MERGE_LOG_DIR, else log/graph under the working directory."""
    return Path(os.environ.get("MERGE_LOG_DIR") or Path.cwd() / "log" / "graph")


def main(argv=None) -> int:
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    if "ROS_DOMAIN_ID" not in os.environ:   # a domain of its own, which no concurrent run holds
        from merge_world.ros_io import claim_domain_id
        os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one sample per tick: thread pools only add latency
    graph = args.graph
    problem = priority_refused(args.loop_priority)
    if problem:
        print(f"merge_run: --loop-priority {problem}", file=sys.stderr)
        return 2
    run = Run(graph, args.agent, Processes(log_dir()), overrides=args.overrides, loop_priority=args.loop_priority)
    actions = actions_of(args)
    collector = ResultCollector(ticks=any(a.needs_ticks for a in actions))
    bridge = graph.bridge
    interrupted, problems, config_error = False, [], False
    t0 = time.monotonic()
    try:
        for action in actions:
            action.prepare(run)
        run.overrides.setdefault(bridge, [])[:0] = [
            f"traffic_model:={args.traffic}", f"seed:={args.seed}", f"episodes:={args.episodes}",
            f"command_deadline:={args.deadline}",
            f"min_subscribers:={len(run.agent_nodes) + run.world_readers}",
            # the launcher, which must see every episode's result, and the actions' readers of it
            f"min_result_subscribers:={1 + run.result_readers}"]
        for name in [bridge, *run.agent_nodes]:
            run.start_node(name)
        print(f"graph: {', '.join([bridge, *run.agent_nodes])} (ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, "
              f"logs in {run.processes.log_dir})", flush=True)
        problems += supervise(run, args, actions, collector, t0)
    except (KeyboardInterrupt, ConfigError) as exc:
        if isinstance(exc, ConfigError):   # a node that cannot be started as described
            print(f"merge_run: {exc}", file=sys.stderr)
            config_error = True
        else:
            interrupted = True
            print("\ninterrupted: stopping the graph", file=sys.stderr)
    finally:
        results = collector.results
        if len(results) == args.episodes and bridge in run.processes.procs:
            try:   # the bridge ends itself after a short linger for its last result: not interrupted in it
                run.processes.procs[bridge].wait(timeout=4.0)
            except Exception:   # noqa: BLE001 (subprocess.TimeoutExpired): it is stopped below
                pass
        action_nodes = {n for a in actions for n in getattr(a, "names", [])}
        host = args.record_in if args.record is not None else ""
        run.processes.stop([n for n in run.processes.procs if n not in action_nodes or n.startswith("relay_")],
                           grace={host: 10.0} if host else None)   # a host drains and closes the recording
        for action in actions:
            problem = action.finish(run, results)
            if problem:
                problems.append(problem)
        collector.close()

    figures, text = summary_of(results, f"{args.agent} on {args.traffic}, seeds {args.seed}.."
                                        f"{args.seed + args.episodes - 1}")
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"agent": args.agent, "traffic": args.traffic, "seed": args.seed,
                                         "episodes": results, "summary": figures, "faults": args.faults,
                                         "relays": args.relays,
                                         "run_ticks": collector.ticks if args.faults else None}, indent=2))
    if interrupted:
        return 130
    if config_error:
        return 2
    for p in problems[1:] if problems and len(results) < args.episodes else problems:
        print(p, file=sys.stderr)
    return 1 if len(results) < args.episodes else 3 if problems else 0


def supervise(run: Run, args, actions: list, collector: "ResultCollector", t0: float) -> list[str]:
    """Until every episode's result came: the actions' ticks, node deaths, the bridge's end, the timeout."""
    procs, bridge = run.processes, run.graph.bridge
    while len(collector.results) < args.episodes:
        collector.spin(0.1)
        if procs.procs[bridge].poll() is not None:
            end = time.monotonic() + 1.0  # collect results still in flight
            while time.monotonic() < end and len(collector.results) < args.episodes:
                collector.spin(0.05)
            if len(collector.results) < args.episodes:
                why = (f"{bridge} exited with {procs.procs[bridge].returncode} after {len(collector.results)} of "
                       f"{args.episodes} episodes; {procs.log(bridge)} ends:\n{log_tail(procs.log(bridge))}")
                print(why, file=sys.stderr)
                return [why]
            return []
        for action in actions:
            if action.needs_ticks:
                action.on_tick(run, collector.ticks)
        # an observer's death (a recorder, the live view) does not stop the graph: its action reports it at the end
        dead = procs.dead(exclude=(bridge, *(n for a in actions if a.observer for n in a.names)))
        if dead:
            why = []
            for n in dead:
                why.append(f"node {n} exited early with code {procs.procs[n].returncode}; {procs.log(n)} ends:\n"
                           f"{log_tail(procs.log(n))}")
                print(why[-1], file=sys.stderr)
            return why
        if args.timeout and time.monotonic() - t0 > args.timeout:
            print("timeout", file=sys.stderr)
            return ["timeout"]
    return []


if __name__ == "__main__":
    sys.exit(main())
