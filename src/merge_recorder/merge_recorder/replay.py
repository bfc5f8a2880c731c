"""Replay a recording into a live graph, or check fresh planner nodes against it (merge_recorder's replay; the
nodes of --check are started by the launcher: merge_check, merge_launch.check, which scripts/replay.py runs).

    source scripts/env.sh
    python scripts/replay.py RECORDING.mcap                       # recorded rate (log time), all recorded topics
    python scripts/replay.py RECORDING.mcap --rate 4              # 4x faster
    python scripts/replay.py RECORDING.mcap --as-fast-as-consumed # lockstep: next world state once answered
    python scripts/replay.py RECORDING.mcap --check               # re-plan every world state with a fresh st_planner
    python scripts/replay.py RECORDING.mcap --check --nodes st_planner --param st_planner:w5:=20.0

Replay publishes the recorded messages raw (the recorded CDR bytes, no conversion) on their recorded topics,
including /clock as recorded, in log-time order, paced by the recorded log times divided by --rate.
--as-fast-as-consumed ignores the recorded times: after each /merge/world_state it waits until every live answer
topic (--answer-topic; default the plan, command and decision topics, which are then not republished) has answered
that (episode_id, tick), at most --answer-timeout s. /rosout and /parameter_events are not replayed by default.

--check starts fresh nodes (--nodes, any names from the graph description's `nodes`: planner, policy, supervisor, a
swapped planner; default st_planner) with their parameter files and --param overrides, brings them up as the
bridge does (the recorded route latched; tick 0 only once every started node subscribes to the world state, each
after its own start-up gate), feeds them the recorded world states one at a time (with /clock set to the state's
stamp), and compares what they publish on the compared topics (default: those of /merge/st_plan, /merge/rl_plan,
/merge/jerk_command, /merge/decision that the started nodes publish and the recording holds; --compare names
topics that must be compared) with the recorded message for the same (episode_id, tick), field by field (exact by
default; --tol, --tolerance FIELD=ABS, --ignore-field). It reports the first differing tick (topic, field,
recorded vs new value), how many ticks differ per topic and field, the supervisor's rules that changed
(recorded -> new), every differing tick with --per-tick, and all of it as JSON with --report. A swapped planner
checked against a recording of ours (--nodes gap_planner ddpg_policy supervisor_via_service) so shows how its
plans and the resulting decisions differ, tick by tick.
Exit code: 0 identical, 1 a difference, or anything asked that could not be compared (a --compare topic that no
node publishes or the recording lacks, a started node that publishes none of the recorded answer topics, a tick
left unanswered); 2 an unusable recording (truncated/corrupt: says how much is readable and how to repair it) or
nodes that fail to start. Run it on a ROS_DOMAIN_ID no other graph uses (--domain-id): a second
/merge/world_state publisher aborts the check.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
import typing
from pathlib import Path

WORLD = "/merge/world_state"
ROUTE = "/merge/route"
ANSWER_TOPICS = ["/merge/st_plan", "/merge/rl_plan", "/merge/jerk_command", "/merge/decision"]


def parse_args(argv=None, add_node_arguments=None) -> argparse.Namespace:
    """``add_node_arguments(parser)``: the launcher's options that choose check mode's nodes (--nodes, --param)."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="merge_replay replays only; --check and its options work through merge_check (merge_launch) or "
               "scripts/replay.py, which start the nodes to check." if add_node_arguments is None else None)
    ap.add_argument("recording", type=Path)
    pace = ap.add_mutually_exclusive_group()
    pace.add_argument("--rate", type=float, default=1.0, help="playback speed factor on the recorded log times")
    pace.add_argument("--as-fast-as-consumed", action="store_true",
                      help="publish the next world state once the live planner answered the previous one")
    ap.add_argument("--topics", nargs="+", help="replay only these topics")
    ap.add_argument("--exclude", action="append", default=None,
                    help="do not replay this topic (repeatable; default /rosout, /parameter_events)")
    ap.add_argument("--answer-topic", action="append", default=None,
                    help=f"lockstep answer topic (repeatable; default {', '.join(ANSWER_TOPICS)})")
    ap.add_argument("--answer-timeout", type=float, default=2.0, help="s to wait for an answer per world state")
    ap.add_argument("--wait-subscribers", type=float, default=3.0,
                    help="s to wait for a subscriber of the world state before publishing")
    ap.add_argument("--check", action="store_true", help="check mode: fresh planner nodes vs the recorded outputs")
    ap.add_argument("--compare", nargs="+", default=None,
                    help="check mode: output topics that must be compared (each one that no started node publishes, "
                         f"or that the recording lacks, fails the check); default: those of {', '.join(ANSWER_TOPICS)} "
                         "that the started nodes publish and the recording holds")
    ap.add_argument("--ignore-field", action="append", default=None,
                    help="check mode: field name not compared (repeatable; decision_time, a wall time, never is)")
    ap.add_argument("--tol", type=float, default=0.0, help="check mode: absolute tolerance on every float field")
    ap.add_argument("--tolerance", action="append", default=[], metavar="[TOPIC:]FIELD=ABS",
                    help="check mode: absolute tolerance of one field (path without indices: s, jerk_command, "
                         "/merge/st_plan:j), for a planner whose floating point is expected to differ (repeatable)")
    ap.add_argument("--expect-subscribers", type=int, default=None,
                    help="check mode: world-state readers of the started nodes to wait for before tick 0 "
                         "(default: one per node)")
    ap.add_argument("--per-tick", action="store_true", help="check mode: print every differing tick")
    ap.add_argument("--report", type=Path, help="check mode: write the comparison (per tick, per field) as JSON")
    ap.add_argument("--tick-timeout", type=float, default=10.0, help="check mode: s to wait for each answer")
    ap.add_argument("--start-timeout", type=float, default=30.0, help="check mode: s for the nodes to come up")
    ap.add_argument("--stop-at-first", action="store_true", help="check mode: stop at the first differing tick")
    ap.add_argument("--limit", type=int, default=0, help="check mode: only the first N world states")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID to run on (default: the environment's)")
    if add_node_arguments is not None:
        add_node_arguments(ap)
    a = ap.parse_args(argv)
    if a.rate <= 0:
        ap.error("--rate must be > 0")
    if a.limit < 0:
        ap.error("--limit must be >= 0")
    a.exclude = ["/rosout", "/parameter_events"] if a.exclude is None else a.exclude
    a.answer_topic = ANSWER_TOPICS if a.answer_topic is None else a.answer_topic
    a.ignore_field = ["decision_time"] + (a.ignore_field or [])   # wall time is never the same
    return a


# ---------------------------------------------------------------------------------------------------- helpers
def key_of(msg) -> tuple[int, int] | None:
    if hasattr(msg, "episode_id") and hasattr(msg, "tick"):
        return (int(msg.episode_id), int(msg.tick))
    return None


def spin_for(node, seconds: float) -> None:
    import rclpy
    end = time.monotonic() + seconds
    while True:
        left = end - time.monotonic()
        if left <= 0:
            return
        rclpy.spin_once(node, timeout_sec=min(left, 0.05))


def spin_until(node, pred, timeout: float) -> bool:
    import rclpy
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        rclpy.spin_once(node, timeout_sec=0.01)
    return pred()


def field_diffs(rec, new, tol: float, ignore: set, path: str = "") -> list[tuple[str, object, object]]:
    """(field path, recorded, new) of every difference between two message_fields() values."""
    if isinstance(rec, dict) and isinstance(new, dict):
        out = []
        for k in rec:
            if k in ignore:
                continue
            out += field_diffs(rec[k], new.get(k), tol, ignore, f"{path}.{k}" if path else k)
        return out
    if isinstance(rec, list) and isinstance(new, list):
        if len(rec) != len(new):
            return [(f"len({path})", len(rec), len(new))]
        out = []
        for i, (x, y) in enumerate(zip(rec, new)):
            out += field_diffs(x, y, tol, ignore, f"{path}[{i}]")
        return out
    if isinstance(rec, float) and isinstance(new, float):
        if math.isnan(rec) and math.isnan(new):
            return []
        if rec == new or (math.isfinite(rec) and math.isfinite(new) and abs(rec - new) <= tol):
            return []
        return [(path, rec, new)]
    return [] if rec == new else [(path, rec, new)]


def make_qos(depth: int = 10):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def answers_qos(reader: bool = False):
    """The QoS of the answer topics (merge_world.ros_io: transient local): a replayed answer reaches a live node's
    answer input, and a reader of this tool gets an answer that was sent before the two ends matched."""
    from merge_world.ros_io import answer_qos, input_qos
    return input_qos(transient_local=True) if reader else answer_qos()


def latched_qos():
    """The route's QoS (transient local, depth 1): a node started after it was published still gets it."""
    from merge_world.ros_io import ROUTE_QOS
    return ROUTE_QOS


# ---------------------------------------------------------------------------------------------------- replay
def replay(a, rec) -> int:
    import rclpy
    from merge_recorder.mcap_io import Decoders
    from rclpy.serialization import deserialize_message
    dec = Decoders(rec)
    topics = rec.topics()
    answers = set(a.answer_topic) if a.as_fast_as_consumed else set()
    selected = {t: s for t, s in topics.items()
                if (a.topics is None or t in a.topics) and t not in a.exclude and t not in answers}
    rclpy.init(args=[])
    node = rclpy.create_node("merge_replay")
    pubs, skipped = {}, {}
    for t, schema in sorted(selected.items()):
        cls = dec.typed(schema)
        if cls is None:
            skipped[t] = schema
            continue
        qos = latched_qos() if t == ROUTE else answers_qos() if t in ANSWER_TOPICS else \
            make_qos(100 if t == "/clock" else 10)
        pubs[t] = (node.create_publisher(cls, t, qos), cls)
    if skipped:
        print("not replayed (unknown type, or recorded with another definition than the installed one): "
              + ", ".join(f"{t} ({dec.skipped.get(s, s)})" for t, s in sorted(skipped.items())))
    if WORLD in skipped:
        print(f"replay: {WORLD} cannot be replayed: {dec.skipped.get(skipped[WORLD])}", file=sys.stderr)
        return 2
    msgs = [m for m in rec.messages if m.topic in pubs]
    if not msgs:
        print("replay: nothing to publish", file=sys.stderr)
        return 2
    seen: dict[str, set] = {t: set() for t in answers}
    subs = []
    if a.as_fast_as_consumed:
        from merge_recorder.mcap_io import import_message_type
        for t in answers:
            schema = topics.get(t) or ("merge_interfaces/msg/JerkCommand" if t.endswith("command") else
                                       "merge_interfaces/msg/MergeDecision" if t.endswith("decision") else
                                       "merge_interfaces/msg/SpeedProfile")
            try:
                cls = import_message_type(schema)
            except LookupError:
                continue
            subs.append(node.create_subscription(cls, t, lambda m, t=t: seen[t].add(key_of(m)), answers_qos(reader=True)))
    if WORLD in pubs:
        spin_until(node, lambda: pubs[WORLD][0].get_subscription_count() > 0, a.wait_subscribers)
    # the writer can see a reader before the reader has matched the writer (discovery is not symmetric in time):
    # the first messages would be lost to it, so let discovery settle
    spin_for(node, 0.5)
    counts: dict[str, int] = {}
    unanswered = 0
    t_start = time.monotonic()
    base = msgs[0].log_time
    try:
        for m in msgs:
            if not a.as_fast_as_consumed:
                target = t_start + (m.log_time - base) * 1e-9 / a.rate
                while time.monotonic() < target:
                    rclpy.spin_once(node, timeout_sec=min(0.05, max(0.0, target - time.monotonic())))
            pub, cls = pubs[m.topic]
            pub.publish(m.data)
            counts[m.topic] = counts.get(m.topic, 0) + 1
            if a.as_fast_as_consumed and m.topic == WORLD:
                k = key_of(deserialize_message(m.data, cls))
                live = [t for t in answers if node.count_publishers(t) > 0]
                if not live:
                    spin_until(node, lambda: any(node.count_publishers(t) > 0 for t in answers), a.answer_timeout)
                    live = [t for t in answers if node.count_publishers(t) > 0]
                if not spin_until(node, lambda: live and all(k in seen[t] for t in live), a.answer_timeout):
                    unanswered += 1
            else:
                rclpy.spin_once(node, timeout_sec=0)
        spin_for(node, 0.2)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
    wall = time.monotonic() - t_start
    print(f"replayed {sum(counts.values())} messages on {len(counts)} topics in {wall:.1f} s"
          + (f" ({unanswered} world states not answered within {a.answer_timeout} s)" if unanswered else ""))
    for t, n in sorted(counts.items()):
        print(f"  {t:32s} {n}")
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# ---------------------------------------------------------------------------------------------------- check
class NodeLauncher(typing.Protocol):
    """What check mode needs of a launcher: the nodes it starts, their overrides, start and stop."""
    names: list[str]
    params: list[str]

    def start(self, log_dir: Path) -> dict[str, subprocess.Popen]: ...

    def stop(self) -> None: ...


def tolerance_of(a):
    """--tolerance FIELD=ABS (FIELD: a field path without indices, e.g. s, jerk_command, ego.speed, or
    TOPIC:FIELD) -> a function (topic, field path) -> the absolute tolerance; --tol for every other float."""
    import re
    table = {}
    for spec in a.tolerance:
        field, _, value = spec.rpartition("=")
        try:
            table[field] = float(value)
        except ValueError:
            raise SystemExit(f"replay: --tolerance {spec!r}: expected FIELD=ABS with ABS a number") from None
        if not field or not table[field] >= 0:
            raise SystemExit(f"replay: --tolerance {spec!r}: expected FIELD=ABS with ABS >= 0")

    def tol(topic: str, path: str) -> float:
        bare = re.sub(r"\[\d+\]", "", path)
        return table.get(f"{topic}:{bare}", table.get(bare, a.tol))
    return tol


def check(a, rec, nodes: NodeLauncher) -> int:
    """Fresh nodes (started by ``nodes``) fed the recorded world states one at a time: every compared topic's answer
    for each (episode, tick), tick 0 included, against the recorded one. Exit 0 identical, 1 a difference or a topic
    that could not be compared, 2 an unusable recording or nodes that do not come up."""
    import collections
    import json

    import rclpy
    from merge_recorder.mcap_io import Decoders, message_fields
    from merge_world.ros_io import new_readers, reader_endpoints
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    dec = Decoders(rec)
    topics = rec.topics()
    if WORLD not in topics or dec.typed(topics[WORLD]) is None:
        print(f"replay --check: {a.recording} has no usable {WORLD} messages", file=sys.stderr)
        return 2
    world_cls = dec.typed(topics[WORLD])
    worlds = rec.on(WORLD)
    if a.limit:
        worlds = worlds[:a.limit]
    if not worlds:
        print(f"replay --check: {a.recording} has no {WORLD} messages", file=sys.stderr)
        return 2
    asked = a.compare or ANSWER_TOPICS
    recorded: dict[str, dict] = {}
    out_cls = {}
    for t in asked:
        if t in topics:
            cls = dec.typed(topics[t])
            if cls is None:
                continue
            out_cls[t] = cls
            idx = recorded.setdefault(t, {})
            for m in rec.on(t):
                idx.setdefault(key_of(deserialize_message(m.data, cls)), m.data)
    if dec.skipped:
        print("skipped (unknown message types): " + "; ".join(dec.skipped))
    if a.compare:
        unrecorded = [t for t in a.compare if t not in out_cls]
        if unrecorded:
            print(f"replay --check: cannot compare {', '.join(unrecorded)}: not in the recording (or of an unknown "
                  "type)", file=sys.stderr)
            return 1
    tol = tolerance_of(a)
    recorded_answers = set(ANSWER_TOPICS) & set(topics)
    log_dir = Path(os.environ.get("MERGE_LOG_DIR") or Path.cwd() / "log") / "replay"
    rclpy.init(args=[])
    node = rclpy.create_node("merge_replay_check")
    spin_for(node, 0.5)   # the nodes already on this domain (a test's, a tool's) are not the started ones
    others = set(node.get_node_names_and_namespaces())
    # ... nor are their world-state readers: the started nodes' readers are told by endpoint, so a reader that was
    # here (or one leaving) cannot stand in for a started node that does not listen yet
    readers_before = reader_endpoints(node, WORLD)
    procs = nodes.start(log_dir)
    got: dict[tuple, bytes] = {}

    def on_output(t):
        def cb(data: bytes) -> None:
            k = key_of(deserialize_message(data, out_cls[t]))
            got.setdefault((t, k), data)
        return cb
    subs = {t: node.create_subscription(out_cls[t], t, on_output(t),
                                        answers_qos(reader=True) if t in ANSWER_TOPICS else make_qos(100), raw=True)
            for t in out_cls}
    world_pub = node.create_publisher(world_cls, WORLD, make_qos())
    clock_pub = node.create_publisher(Clock, "/clock", make_qos())
    if ROUTE in topics and dec.typed(topics[ROUTE]) is not None:   # latched: the nodes that need it wait for it
        route_pub = node.create_publisher(dec.typed(topics[ROUTE]), ROUTE, latched_qos())
        route_pub.publish(rec.on(ROUTE)[-1].data)
    else:
        print(f"replay --check: the recording has no {ROUTE}; nodes that need the route (ddpg_policy, the "
              "supervisor) will not subscribe to the world state", file=sys.stderr)
    code = 0
    try:
        def dead():
            return [n for n, p in procs.items() if p.poll() is not None]

        def fail_start(why: str) -> int:
            print(f"replay --check: {why}; logs in {log_dir}", file=sys.stderr)
            for n in nodes.names:
                print(f"--- {n}.log (tail)\n" + "".join(open(log_dir / f"{n}.log").readlines()[-15:]),
                      file=sys.stderr)
            return 2

        # The nodes come up the way the bridge brings them up: every node of the graph subscribes to the world state
        # once its own start-up gate holds (its outputs matched, its inputs there), so tick 0 goes out only when all
        # of them listen; each node creates its publishers before that subscription, so what they publish is known.
        expected = a.expect_subscribers if a.expect_subscribers is not None else len(nodes.names)

        me = node.get_name()

        def started_readers() -> int:
            return new_readers(node, WORLD, readers_before)

        def listeners() -> list[tuple[str, str]]:
            """The started nodes that subscribe to the world state (not this checker, not nodes that were here)."""
            return sorted({(i.node_name, i.node_namespace) for i in node.get_subscriptions_info_by_topic(WORLD)}
                          - others - {(me, node.get_namespace())})

        def silent() -> list[str]:
            """Started nodes that take the world state but publish none of the recorded answer topics (yet)."""
            out = []
            for n, ns in listeners():
                ns = ns if ns.startswith("/") else "/" + ns
                try:
                    topics_of = {t for t, _ in node.get_publisher_names_and_types_by_node(n, ns)}
                except Exception:  # noqa: BLE001 - the node left the graph meanwhile: it publishes nothing
                    topics_of = set()
                if not topics_of & recorded_answers:
                    out.append(f"{ns.rstrip('/')}/{n}")
            return out

        def ready():
            if started_readers() < expected or silent():
                return False
            if not all(node.count_publishers(t) > 0 for t in (a.compare or [])):
                return False
            act = [t for t in subs if node.count_publishers(t) > 0]
            return all(subs[t].get_publisher_count() >= node.count_publishers(t) for t in act)
        up = spin_until(node, lambda: ready() or dead(), a.start_timeout)
        came_up = started_readers()
        if dead() or came_up < expected:
            return fail_start(f"node(s) exited: {', '.join(dead())}" if dead() else
                              f"{came_up} of the {expected} expected subscribers of "
                              f"{WORLD} came up within {a.start_timeout} s")
        if up:
            spin_for(node, 0.5)  # the rest of the nodes' endpoints
        published = {t for t in subs if node.count_publishers(t) > 0}
        missing = [t for t in (a.compare or []) if t not in published]
        if missing or silent():
            why = [f"{', '.join(missing)}, which no started node publishes"] if missing else []
            why += [f"node(s) {', '.join(silent())} publish none of the recorded answer topics "
                    f"({', '.join(sorted(recorded_answers)) or 'none recorded'})"] if silent() else []
            print("replay --check: cannot compare what was asked: " + "; ".join(why), file=sys.stderr)
            return 1
        active = [t for t in asked if t in published]
        if not active:
            print("replay --check: cannot compare what was asked: the started nodes publish none of "
                  f"{', '.join(asked)} that the recording holds", file=sys.stderr)
            return 1
        strangers = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name} on {t}" for t in active
                            for i in node.get_publishers_info_by_topic(t) if (i.node_name, i.node_namespace) in others})
        if strangers:
            print(f"replay --check: nodes that were running before the check also publish: {', '.join(strangers)}; "
                  "use --domain-id", file=sys.stderr)
            return 2
        not_pub = [t for t in out_cls if t not in published]
        print(f"check: {len(worlds)} world states -> {' + '.join(nodes.names)}; comparing {', '.join(active)}"
              + (f" (recorded, not published by the started nodes: {', '.join(not_pub)})" if not_pub else ""),
              flush=True)
        first = None
        differing = 0
        checked = 0
        ignore = set(a.ignore_field)
        by_field: collections.Counter = collections.Counter()   # (topic, field) -> ticks where it differs
        unanswered: collections.Counter = collections.Counter()
        rule_changes: collections.Counter = collections.Counter()
        per_tick = []
        for m in worlds:
            if node.count_publishers(WORLD) > 1:
                print("replay --check: another node publishes /merge/world_state on this ROS_DOMAIN_ID "
                      f"({os.environ.get('ROS_DOMAIN_ID', '0')}); use --domain-id", file=sys.stderr)
                return 2
            w = deserialize_message(m.data, world_cls)
            k = key_of(w)
            clock_pub.publish(Clock(clock=w.header.stamp))
            world_pub.publish(m.data)
            spin_until(node, lambda: all((t, k) in got for t in active) or dead(), a.tick_timeout)
            if dead():
                print(f"replay --check: node(s) exited: {', '.join(dead())}; logs in {log_dir}", file=sys.stderr)
                return 2
            checked += 1
            diffs = []
            for t in active:
                r_raw, n_raw = recorded[t].get(k), got.get((t, k))
                if r_raw == n_raw and n_raw is not None:
                    continue
                if r_raw is None or n_raw is None:
                    if n_raw is None:
                        unanswered[t] += 1
                    diffs.append((t, "<message>", "none (not in the recording)" if r_raw is None else "published",
                                  "none (no answer within --tick-timeout)" if n_raw is None else "published"))
                    continue
                rec_msg, new_msg = (message_fields(deserialize_message(raw, out_cls[t])) for raw in (r_raw, n_raw))
                fd = field_diffs(rec_msg, new_msg, 0.0, ignore)
                fd = [(f, rv, nv) for f, rv, nv in fd if not within(rv, nv, tol(t, f))]
                diffs += [(t, f, rv, nv) for f, rv, nv in fd]
                if fd and "rule" in rec_msg and rec_msg["rule"] != new_msg.get("rule"):
                    rule_changes[(rec_msg["rule"], new_msg.get("rule"))] += 1
            for t, f in {(t, field_name(f)) for t, f, _, _ in diffs}:
                by_field[(t, f)] += 1
            if diffs:
                differing += 1
                per_tick.append({"episode": k[0], "tick": k[1],
                                 "diffs": [{"topic": t, "field": f, "recorded": repr(rv), "new": repr(nv)}
                                           for t, f, rv, nv in diffs[:50]]})
                if a.per_tick:
                    print(f"  episode {k[0]} tick {k[1]}: " + "; ".join(
                        f"{t} {f} {rv!r} -> {nv!r}" for t, f, rv, nv in diffs[:4])
                        + (f" (+{len(diffs) - 4} more)" if len(diffs) > 4 else ""))
                if first is None:
                    first = (k, diffs)
                    if not a.per_tick:
                        print(f"first difference: episode {k[0]} tick {k[1]}")
                        for t, f, rv, nv in diffs[:12]:
                            print(f"  {t} {f}: recorded {rv!r} vs new {nv!r}")
                        if len(diffs) > 12:
                            print(f"  ... and {len(diffs) - 12} more differing fields at this tick")
                if a.stop_at_first:
                    break
        if first is None:
            e0, k0 = key_of(deserialize_message(worlds[0].data, world_cls))
            print(f"identical: {checked} ticks from episode {e0} tick {k0}, every answer on {', '.join(active)}")
        else:
            print(f"different: {differing} of {checked} checked ticks differ (first: episode {first[0][0]} "
                  f"tick {first[0][1]})")
            for (t, f), n in sorted(by_field.items(), key=lambda x: (-x[1], x[0])):
                print(f"  {t} {f}: {n} ticks")
            for t, n in sorted(unanswered.items()):
                print(f"  {t}: no answer on {n} ticks")
            if rule_changes:
                print("  rules changed (recorded -> new): " + ", ".join(
                    f"{r} -> {n_}: {c}" for (r, n_), c in rule_changes.most_common()))
            code = 1
        if a.report:
            a.report.parent.mkdir(parents=True, exist_ok=True)
            a.report.write_text(json.dumps({
                "recording": str(a.recording), "nodes": nodes.names, "params": nodes.params, "compared": active,
                "not_published": not_pub, "checked_ticks": checked, "differing_ticks": differing,
                "identical": first is None, "by_field": [{"topic": t, "field": f, "ticks": n}
                                                         for (t, f), n in sorted(by_field.items())],
                "unanswered": dict(unanswered),
                "rule_changes": [{"recorded": r, "new": n_, "ticks": c} for (r, n_), c in rule_changes.items()],
                "ticks": per_tick}, indent=1))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        code = 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        nodes.stop()
    return code


def field_name(path: str) -> str:
    """A field path without its indices: s[3] -> s, vehicles[2].speed -> vehicles.speed."""
    import re
    return re.sub(r"\[\d+\]", "", path)


def within(rec, new, tol: float) -> bool:
    return isinstance(rec, float) and isinstance(new, float) and math.isfinite(rec) and math.isfinite(new) \
        and abs(rec - new) <= tol


def main(argv=None, add_node_arguments=None, launcher_of=None) -> int:
    """merge_replay. Check mode needs a launcher: ``launcher_of(args) -> NodeLauncher`` (merge_launch.check)."""
    a = parse_args(argv, add_node_arguments)
    if a.check and launcher_of is None:
        print("merge_replay: --check starts nodes from a graph description: run it as merge_check (merge_launch) "
              "or scripts/replay.py", file=sys.stderr)
        return 2
    if a.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(a.domain_id)
    elif a.check and "ROS_DOMAIN_ID" not in os.environ:   # its own nodes: a domain no other run holds
        from merge_world.ros_io import claim_domain_id
        os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    from merge_recorder.mcap_io import RecordingError, load_recording
    try:
        rec = load_recording(a.recording)
    except RecordingError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    return check(a, rec, launcher_of(a)) if a.check else replay(a, rec)


if __name__ == "__main__":
    sys.exit(main())
