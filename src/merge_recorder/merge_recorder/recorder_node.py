"""recorder node: records every topic of the graph into one MCAP file (raw CDR, ros2msg schemas, zstd chunks).

Topics: those named in ``topics`` ("name:pkg/msg/Type", subscribed at start-up, so nothing published after the
recorder is up is missed) plus every topic discovered every ``discovery_period`` s (get_topic_names_and_types),
minus ``exclude`` (fnmatch patterns). Each is subscribed raw (bytes, no Python conversion) with a QoS that matches
its publishers (best effort / transient local where every publisher is), depth ``depth``.

Batch takes: the subscriptions belong to a second node that no executor spins, so a message does not wake the
recorder's Python thread (a lockstep graph publishes ~7 messages a tick, ~100 ticks a second, and each wake-up on a
2-core machine delays the graph's own hops); every ``take_period`` s one timer takes everything queued on every
subscription, orders the batch by receive time and writes it (and, when due, discovers topics and writes the chunk).
Log time = the DDS receive timestamp, publish time = the writer's source timestamp (both wall clock, from the message
info of each take).

Where it runs: this module's main() is the recorder in a process of its own; recording_container.py runs it in the
process of a graph node (merge_run's default: the supervisor), where its readers share that node's DDS participant
and are not woken per message.

Reliability (``reliability``): "best_effort" (the default) subscribes every volatile topic best effort, so the
recorder never acknowledges a sample: a reliable reader costs each publisher's process an ACKNACK wake-up per
heartbeat and the recorder a timer event (scripts/bench_recording.py --compare-param reliability:=match measures
both in one run). Over shared memory on one host a best-effort sample is lost only when the recorder's receive
queue overflows, and a reliable one then too, once the publisher's depth-10 history has moved on. A topic whose
publishers all offer transient local (latched) stays reliable and transient local. "match" subscribes reliable unless
a publisher is best effort (rosbag2's rule).

Losses are counted, not silent: on a topic with one publisher, a gap in the publisher's sequence numbers is that many
messages lost (logged, and listed in the "recorder" metadata record); topics taken while they had several publishers
cannot be checked that way and are listed as unchecked.

A topic whose type has no .msg definition under the ament prefixes or no Python class is skipped, logged once and
listed in the "recorder" metadata record at close; the recorder never takes the graph down (every callback catches).

Metadata records: "run" (scenario, traffic model, seeds, agent, code revision, start time, ...), "config_files"
(the contents of config/*.yaml), "models" (sha256 of models/**/actor.pt), "bridge_parameters" (read from the
running /sumo_bridge node's parameter service), and at close "recorder" (message counts, skipped topics, stop time).

Start-up gate (``wait_for_graph`` > 0, set by merge_run --record): the bridge starts its first episode once
``min_subscribers`` nodes subscribe the world state, but each process discovers the others at its own pace, so a
recorder could still be blind to a planner's publishers when tick 0 goes out. With the gate, the recorder subscribes
the world state (and so counts for the bridge) only once it sees ``wait_for_graph`` other world-state subscribers
and a command publisher, i.e. once it has discovered, and therefore matched, the whole graph.

Pause and resume (services ``~/pause`` and ``~/resume``, std_srvs/Trigger, as rosbag2's): pausing takes and writes
what is queued, then removes every subscription, so a paused recorder costs the graph nothing (no DDS delivery to
it, no wake-ups); resuming subscribes the same topics again (discovery goes on too). What is published meanwhile is
not recorded; the intervals are listed in the "recorder" metadata record ("pauses", ns since the epoch).

Durability: a chunk is closed and written whenever it reaches ``chunk_size`` bytes or is ``flush_period`` s old,
and the file is flushed after every chunk, so after a kill -9 everything but the last <= flush_period + take_period
s (1.2 s by default) is in complete chunks (scripts/repair_mcap.py recovers them). SIGINT/SIGTERM: the queued messages are taken until none
came for ``drain_quiet`` s (a recorder in its own process runs at a lower priority than the graph: it may be behind)
or, when the graph goes on without it, until it has taken a message published after the signal (it has caught up
with the moment it was stopped); then the "recorder" metadata and the summary/footer are written, exit 0.
"""
from __future__ import annotations

import datetime as dt
import fnmatch
import json
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from merge_world.config import ConfigError, share_dir
from merge_world.provenance import code_revision, sha256_file
from merge_world.ros_io import declare_params, make_executor, observer_qos, reject_unknown_params, stop_on_signals
from merge_world.msg_types import MESSAGE_ENCODING, SCHEMA_ENCODING, UnknownType, canonical_type, \
    import_message_type, message_definition

from .mcap_io import use_zstd_level

DEFAULT_TOPICS = [
    "/merge/world_state:merge_interfaces/msg/WorldState",
    "/merge/route:merge_interfaces/msg/EgoRoute",
    "/merge/jerk_command:merge_interfaces/msg/JerkCommand",
    "/merge/episode_result:merge_interfaces/msg/EpisodeResult",
    "/merge/st_plan:merge_interfaces/msg/SpeedProfile",
    "/merge/rl_plan:merge_interfaces/msg/SpeedProfile",
    "/merge/decision:merge_interfaces/msg/MergeDecision",
    "/merge/markers:visualization_msgs/msg/MarkerArray",
    "/clock:rosgraph_msgs/msg/Clock",
]
LATCHED_TYPES = {"merge_interfaces/msg/EgoRoute"}   # published once, transient local: subscribed so even before
                                                    # a writer appears (the route, under whatever name)


# the packages whose installed configuration (share/<pkg>/config/*.yaml) and shipped models a recording records
STACK_PACKAGES = ("merge_world", "sumo_bridge", "st_planner", "ddpg_policy", "merge_supervisor", "gap_planner")


def default_output() -> Path:
    return Path.cwd() / "runs" / "recordings" / (dt.datetime.now().strftime("%Y%m%d-%H%M%S") + ".mcap")


def installed_config_files() -> dict[str, Path]:
    """``package://PKG/config/NAME.yaml`` -> path, for every installed stack package (those not installed: none)."""
    files = {}
    for pkg in STACK_PACKAGES:
        try:
            folder = share_dir(pkg) / "config"
        except ConfigError:
            continue
        for f in sorted(folder.glob("*.yaml")):
            files[f"package://{pkg}/config/{f.name}"] = f
    return files


@dataclass(frozen=True)
class RecorderParams:
    output: str = ""                 # MCAP path; default runs/recordings/<timestamp>.mcap under the working directory
    topics: list = field(default_factory=lambda: list(DEFAULT_TOPICS))  # "topic:pkg/msg/Type" subscribed at once
    exclude: list = field(default_factory=lambda: [""])  # fnmatch patterns of topics not to record ("" = none)
    discovery_period: float = 0.25   # s (wall) between topic discoveries
    take_period: float = 0.2         # s (wall) between batch takes of every subscription's queue: each take wakes
                                     # the process and visits every subscription, so fewer, larger ones
    depth: int = 1000                # subscription queue depth (keep last): ~10 s of a lockstep graph, for a
                                     # recorder at a lower priority than the graph, behind while the graph is busy
    drain_quiet: float = 0.3         # s (wall): at SIGINT/SIGTERM, take messages until none came for this long
    drain_timeout: float = 20.0      # s (wall): ... or this long at most
    chunk_size: int = 1 << 20        # bytes (uncompressed) per chunk
    flush_period: float = 1.0        # s (wall): a chunk is written at least this often (bounds kill -9 loss)
    compression: str = "zstd"        # zstd | lz4 | none
    zstd_level: int = 1              # 1..22; level 1 is cheaper than zstd's default 3 for slightly larger chunks
                                     # (the recorder's CPU is what the graph pays for)
    reliability: str = "best_effort"  # best_effort (volatile topics; latched ones stay reliable) | match (see doc)
    # what the run was; written into the "run" metadata record (the bridge's own parameters are read as well)
    scenario: str = ""               # scenario file (default: the installed package://sumo_bridge/config/scenario.yaml)
    traffic_model: str = ""
    seed: int = -1
    episodes: int = -1
    agent: str = ""
    config_dir: str = ""             # a folder whose *.yaml are recorded too (merge_run: the graph description's folder)
    models_dir: str = ""             # a folder whose */actor.pt hashes are recorded (default: the installed models)
    bridge_node: str = "/sumo_bridge"
    # start-up gate: > 0 holds the world-state subscription back until this many other nodes subscribe the world
    # state and a command publisher exists (see the module doc); 0 subscribes at once
    wait_for_graph: int = 0
    wait_for_graph_timeout: float = 30.0   # s (wall), then subscribe anyway
    world_topic: str = "/merge/world_state"
    command_topic: str = "/merge/jerk_command"

    def __post_init__(self) -> None:
        if self.compression not in ("zstd", "lz4", "none"):
            raise ConfigError(f"recorder.compression must be zstd, lz4 or none, got {self.compression!r}")
        if not 1 <= self.zstd_level <= 22:
            raise ConfigError(f"recorder.zstd_level must be 1..22, got {self.zstd_level}")
        if self.reliability not in ("match", "best_effort"):
            raise ConfigError(f"recorder.reliability must be match or best_effort, got {self.reliability!r}")
        bad = [f"{k} = {getattr(self, k)!r}" for k in ("chunk_size", "flush_period", "discovery_period", "depth",
                                                        "drain_quiet", "drain_timeout", "take_period") if getattr(self, k) <= 0]
        if bad:
            raise ConfigError(f"recorder: must be > 0: {', '.join(bad)}")


class SequenceGaps:
    """Messages lost per topic, from the publication sequence numbers DDS gives every take: a publisher numbers its
    messages 1, 2, 3, ..., so on a topic with one publisher a jump from n to n + k means k - 1 messages never arrived.
    A smaller number than the last is a new publisher (restarted): counting starts again. Batches taken while the
    topic had several matched publishers (their numbers interleave) are not checked; those topics are listed."""

    def __init__(self) -> None:
        self.last: dict[str, int] = {}      # topic -> last sequence number taken
        self.lost: dict[str, int] = {}      # topic -> messages missing
        self.unchecked: set[str] = set()

    def update(self, topic: str, publishers: int, sequence: list) -> int:
        """Account one batch of ``topic`` (sequence numbers in take order; None where the RMW gives none) taken
        while ``publishers`` publishers were matched; returns the messages found missing."""
        if publishers > 1 or sequence[0] is None:
            self.last.pop(topic, None)
            self.unchecked.add(topic)
            return 0
        last, missing = self.last.get(topic), 0
        for seq in sequence:
            if last is not None and seq > last + 1:
                missing += seq - last - 1
            last = seq
        self.last[topic] = last
        if missing:
            self.lost[topic] = self.lost.get(topic, 0) + missing
        return missing

    def forget(self) -> None:
        """Nothing taken for a while on purpose (paused): the next numbers start afresh."""
        self.last.clear()


class Recorder(Node):
    def __init__(self, **node_kwargs) -> None:
        """``node_kwargs`` go to rclpy's Node: recording_container.py gives the recorder its own ``cli_args`` and
        ``use_global_arguments=False``, so that the host node's parameters do not reach it."""
        super().__init__("recorder", **node_kwargs)
        self.p = declare_params(self, RecorderParams)
        reject_unknown_params(self)
        from mcap.writer import CompressionType, Writer
        self.path = Path(self.p.output) if self.p.output else default_output()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.file = open(self.path, "wb")
        use_zstd_level(self.p.zstd_level)
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        self.writer = Writer(self.file, chunk_size=self.p.chunk_size, compression=comp[self.p.compression])
        self.writer.start(profile="ros2", library="merge_recorder")
        self.started_ns = time.time_ns()
        self.closed = False
        self.last_message = time.monotonic()   # of the newest message taken (the drain at close waits for quiet)
        self.newest_source_ns = 0              # the latest publish (source) time taken, ns since the epoch
        self.schemas: dict[str, int] = {}        # type -> schema id
        self.channels: dict[str, int] = {}       # topic -> channel id (registered at the first message)
        self.subs: dict[str, object] = {}        # topic -> subscription (on self.readers)
        self.readers = rclpy.create_node("recorder_readers", context=self.context,   # never spun: see the module doc
                                         use_global_arguments=node_kwargs.get("use_global_arguments", True))
        self.types: dict[str, str] = {}          # topic -> type
        self.counts: dict[str, int] = {}
        self.gaps = SequenceGaps()
        self.skipped: dict[str, str] = {}        # "topic (type)" -> why
        self.errors = 0
        self.unflushed = 0
        self.last_flush = time.monotonic()
        self.bridge_params_state = "pending"
        self._param_futures = None
        try:
            self.write_start_metadata()
        except OSError as exc:   # a full disk: the node goes on (the graph must not stall on it) and fails at close
            self.errors += 1
            self.get_logger().error(f"recorder: cannot write {self.path}: {exc}")
        self.gated: str | None = None      # the world-state type while its subscription is held back
        self.paused_topics: dict[str, str] | None = None   # while paused: topic -> type, to subscribe on resume
        self.pauses: list[list[int | None]] = []          # [start_ns, end_ns] of every pause
        self.gate_since = time.monotonic()
        for spec in self.p.topics:
            topic, _, type_name = str(spec).partition(":")
            topic, type_name = topic.strip(), type_name.strip()
            if topic == self.p.world_topic and self.p.wait_for_graph > 0:
                self.gated = type_name
            elif topic and type_name:
                self.subscribe(topic, type_name)
        self.next_discovery = time.monotonic() + self.p.discovery_period
        # one timer for takes, discovery and flushes: every wake-up of this process costs the graph a core
        self.tick_timer = self.create_timer(self.p.take_period, self.safe(self.on_timer))
        self.create_service(Trigger, "~/pause", self.answering(self.pause))
        self.create_service(Trigger, "~/resume", self.answering(self.resume))
        self.discover()
        self.get_logger().info(f"recording to {self.path}")

    # ------------------------------------------------------------------ helpers
    def safe(self, fn):
        def wrapped(*a):
            try:
                fn(*a)
            except Exception as exc:  # noqa: BLE001 - the recorder must never take the graph down
                self.errors += 1
                self.get_logger().error(f"recorder: {fn.__name__}: {type(exc).__name__}: {exc}",
                                        throttle_duration_sec=2.0)
        wrapped.__name__ = getattr(fn, "__name__", "callback")
        return wrapped

    def excluded(self, topic: str) -> bool:
        return any(pat and fnmatch.fnmatchcase(topic, pat) for pat in self.p.exclude)

    def skip(self, topic: str, type_name: str, why: str) -> None:
        key = f"{topic} ({type_name})"
        if key not in self.skipped:
            self.skipped[key] = why
            self.get_logger().warning(f"not recording {key}: {why}")

    def qos_for(self, topic: str, type_name: str) -> QoSProfile:
        return observer_qos(self, topic, self.p.depth, self.p.reliability == "best_effort",
                            latched=canonical_type(type_name) in LATCHED_TYPES)

    # ------------------------------------------------------------------ topics
    def subscribe(self, topic: str, type_name: str) -> None:
        if topic in self.subs or self.excluded(topic):
            return
        key = f"{topic} ({type_name})"
        if key in self.skipped:
            return
        try:
            type_name = canonical_type(type_name)
            cls = import_message_type(type_name)
            if type_name not in self.schemas:
                text = message_definition(type_name)
                self.schemas[type_name] = self.writer.register_schema(type_name, SCHEMA_ENCODING, text.encode())
        except UnknownType as exc:
            self.skip(topic, type_name, str(exc))
            return
        self.types[topic] = type_name
        self.subs[topic] = self.readers.create_subscription(cls, topic, lambda _data: None, self.qos_for(topic, type_name),
                                                            raw=True)

    def discover(self) -> None:
        if self.paused_topics is not None:
            return
        if self.gated is not None:
            others = self.count_subscribers(self.p.world_topic)
            if (others >= self.p.wait_for_graph and self.count_publishers(self.p.command_topic) > 0) or \
                    time.monotonic() - self.gate_since > self.p.wait_for_graph_timeout:
                world_type, self.gated = self.gated, None
                self.discover()                              # every publisher seen so far is subscribed (matched)
                self.subscribe(self.p.world_topic, world_type)
                self.get_logger().info(f"graph up ({others} world-state subscribers): recording "
                                       f"{self.p.world_topic}")
                return
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or self.excluded(topic) or (self.gated is not None and topic == self.p.world_topic):
                continue
            if len(types) != 1:
                self.skip(topic, ",".join(types), "more than one type on the topic")
                continue
            self.subscribe(topic, types[0])
        self.maybe_fetch_bridge_params()

    def on_timer(self) -> None:
        self.take_all()
        now = time.monotonic()
        if now >= self.next_discovery:
            self.next_discovery = now + self.p.discovery_period
            self.discover()
        self.maybe_flush()

    def take_all(self) -> int:
        """Take every queued message of every subscription, write them in receive-time order; returns how many."""
        batch = []
        for topic, sub in list(self.subs.items()):
            start = len(batch)
            with sub.handle:
                while (got := sub.handle.take_message(sub.msg_type, True)) is not None:
                    data, info = got
                    batch.append((info["received_timestamp"], info["source_timestamp"], topic, data,
                                  info.get("publication_sequence_number")))
            if len(batch) > start:
                self.check_sequence(topic, sub, batch[start:])
        batch.sort(key=lambda b: b[0])
        if batch:
            self.newest_source_ns = max(self.newest_source_ns, max(b[1] for b in batch))
        for received, source, topic, data, _ in batch:
            try:
                cid = self.channels.get(topic)
                if cid is None:
                    cid = self.writer.register_channel(topic, MESSAGE_ENCODING, self.schemas[self.types[topic]],
                                                       {"type": self.types[topic]})
                    self.channels[topic] = cid
                n = self.counts.get(topic, 0)
                self.writer.add_message(cid, log_time=received, data=bytes(data), publish_time=source, sequence=n)
                self.counts[topic] = n + 1
                self.unflushed += 1
            except Exception as exc:  # noqa: BLE001 - one bad message must not cost the rest of the batch
                self.errors += 1
                self.get_logger().error(f"recorder: {topic}: {type(exc).__name__}: {exc}", throttle_duration_sec=2.0)
        if batch:
            self.last_message = time.monotonic()
        return len(batch)

    def check_sequence(self, topic: str, sub, taken: list) -> None:
        missing = self.gaps.update(topic, sub.get_publisher_count(), [t[4] for t in taken])
        if missing:
            self.get_logger().warning(f"{topic}: {missing} messages lost (gap in the publisher's sequence numbers; "
                                      f"{self.gaps.lost[topic]} so far)", throttle_duration_sec=2.0)

    def answering(self, fn):
        """A Trigger service callback over ``fn() -> message``: a refusal (ValueError) or a failure is the answer,
        never an exception in the executor (the recorder must not go down)."""
        def callback(_request, response):
            try:
                response.success, response.message = True, fn()
            except Exception as exc:  # noqa: BLE001
                if not isinstance(exc, ValueError):
                    self.errors += 1
                response.success, response.message = False, f"{type(exc).__name__}: {exc}"
            return response
        return callback

    def pause(self) -> str:
        if self.paused_topics is not None:
            raise ValueError("already paused")
        try:
            self.take_all()
        finally:   # a failed last take must not keep the graph paying for a paused recorder
            self.paused_topics = {t: self.types[t] for t in self.subs}
            for sub in self.subs.values():
                self.readers.destroy_subscription(sub)
            self.subs.clear()
            self.gaps.forget()              # what is published while paused is not a loss
            self.tick_timer.cancel()        # nothing to take: a paused recorder does not wake
            self.pauses.append([time.time_ns(), None])
        self.flush()
        return f"paused: {len(self.paused_topics)} topics unsubscribed"

    def resume(self) -> str:
        if self.paused_topics is None:
            raise ValueError("not paused")
        topics, self.paused_topics = self.paused_topics, None
        self.pauses[-1][1] = time.time_ns()
        self.tick_timer.reset()
        for topic, type_name in topics.items():
            self.subscribe(topic, type_name)
        self.discover()
        return f"resumed: {len(self.subs)} topics subscribed"

    def maybe_flush(self) -> None:
        if self.unflushed and time.monotonic() - self.last_flush >= self.p.flush_period:
            self.flush()

    def flush(self) -> None:
        self.writer.flush()   # closes the chunk in progress, writes it and its message indexes, flushes the file
        self.unflushed = 0
        self.last_flush = time.monotonic()

    # ------------------------------------------------------------------ metadata
    def write_start_metadata(self) -> None:
        installed = installed_config_files()
        scenario = Path(self.p.scenario) if self.p.scenario else \
            installed.get("package://sumo_bridge/config/scenario.yaml", Path("scenario.yaml"))
        run = {
            "scenario_file": str(scenario),
            "scenario": scenario.read_text() if scenario.is_file() else "",
            "traffic_model": self.p.traffic_model,
            "seed": str(self.p.seed) if self.p.seed >= 0 else "",
            "episodes": str(self.p.episodes) if self.p.episodes >= 0 else "",
            "seeds": (f"{self.p.seed}..{self.p.seed + self.p.episodes - 1}"
                      if self.p.seed >= 0 and self.p.episodes > 0 else ""),
            "agent": self.p.agent,
            "code_revision": code_revision(),
            "recorder_start_time": dt.datetime.fromtimestamp(self.started_ns * 1e-9, tz=dt.timezone.utc).isoformat(),
            "recorder_start_time_ns": str(self.started_ns),
            "host": socket.gethostname(),
            "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0"),
            "rmw_implementation": os.environ.get("RMW_IMPLEMENTATION", ""),
            "output": str(self.path),
        }
        self.writer.add_metadata("run", run)
        sources = dict(installed)
        if self.p.config_dir and Path(self.p.config_dir).is_dir():
            sources.update({str(f): f for f in sorted(Path(self.p.config_dir).glob("*.yaml"))})
        files = {}
        for key, f in sources.items():
            try:
                files[key] = f.read_text()
            except OSError as exc:
                files[key] = f"<unreadable: {exc}>"
        self.writer.add_metadata("config_files", files)
        models = {}
        if self.p.models_dir:
            roots = [("", Path(self.p.models_dir))]
        else:
            try:
                roots = [("package://ddpg_policy/models/", share_dir("ddpg_policy") / "models")]
            except ConfigError:
                roots = []
        for prefix, folder in roots:
            if folder.is_dir():
                for f in sorted(folder.rglob("actor.pt")):
                    models[prefix + str(f.relative_to(folder)) if prefix else str(f)] = sha256_file(f)
        self.writer.add_metadata("models", models)
        self.file.flush()

    def maybe_fetch_bridge_params(self) -> None:
        """Once the bridge is up, ask its parameter service for every parameter (the truth about seeds, traffic)."""
        if self.bridge_params_state != "pending":
            return
        name = self.p.bridge_node
        ns, _, base = name.rpartition("/")
        if (base, ns or "/") not in self.get_node_names_and_namespaces():
            return
        from rcl_interfaces.srv import GetParameters, ListParameters
        if self._param_futures is None:
            if getattr(self, "_list_cli", None) is None:
                self._list_cli = self.create_client(ListParameters, f"{name}/list_parameters")
                self._get_cli = self.create_client(GetParameters, f"{name}/get_parameters")
            if not self._list_cli.service_is_ready():
                return
            self._param_futures = [self._list_cli.call_async(ListParameters.Request()), None]
            self._param_names = None
            self._param_deadline = time.monotonic() + 5.0
            self.bridge_params_state = "asking"
            self._param_timer = self.create_timer(0.1, self.safe(self.poll_bridge_params))

    def poll_bridge_params(self) -> None:
        if self.bridge_params_state != "asking":
            return
        from rcl_interfaces.srv import GetParameters
        lf, gf = self._param_futures
        if time.monotonic() > self._param_deadline:
            self.bridge_params_state = "timeout"
        elif gf is None and lf.done():
            names = list(lf.result().result.names)
            self._param_names = names
            self._param_futures[1] = self._get_cli.call_async(GetParameters.Request(names=names))
        elif gf is not None and gf.done():
            values = gf.result().values
            out = {n: json.dumps(param_value(v)) for n, v in zip(self._param_names, values)}
            out["node"] = self.p.bridge_node
            self.writer.add_metadata("bridge_parameters", out)
            self.file.flush()
            self.bridge_params_state = "done"
        if self.bridge_params_state != "asking":
            self._param_timer.cancel()

    # ------------------------------------------------------------------ close
    def drain(self) -> None:
        """Take what is queued before closing: a recorder at a lower priority can be behind the graph by thousands of
        messages; a graph that goes on never falls quiet, so stop once a message published after this call was
        taken (or none came for ``drain_quiet`` s, or after ``drain_timeout`` s)."""
        stop_ns = time.time_ns()
        end = time.monotonic() + self.p.drain_timeout
        self.last_message = time.monotonic()
        while time.monotonic() < end and time.monotonic() - self.last_message < self.p.drain_quiet \
                and self.newest_source_ns < stop_ns:
            try:
                taken = self.take_all()
            except Exception as exc:  # noqa: BLE001 - close the file with what was taken
                print(f"recorder: draining stopped: {type(exc).__name__}: {exc}", file=sys.stderr)
                break
            if not taken:
                time.sleep(0.02)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        stop_ns = time.time_ns()
        self.writer.add_metadata("recorder", {
            "stop_time": dt.datetime.fromtimestamp(stop_ns * 1e-9, tz=dt.timezone.utc).isoformat(),
            "duration_s": f"{(stop_ns - self.started_ns) * 1e-9:.3f}",
            "message_counts": json.dumps(self.counts, sort_keys=True),
            "skipped_topics": json.dumps(self.skipped, sort_keys=True),
            "lost_messages": json.dumps(self.gaps.lost, sort_keys=True),
            "loss_unchecked_topics": json.dumps(sorted(self.gaps.unchecked)),
            "callback_errors": str(self.errors),
            "pauses": json.dumps(self.pauses),
            "bridge_parameters": self.bridge_params_state,
        })
        self.writer.finish()
        self.file.close()
        total = sum(self.counts.values())
        self.get_logger().info(f"closed {self.path}: {total} messages on {len(self.counts)} topics"
                               + (f"; skipped {', '.join(sorted(self.skipped))}" if self.skipped else ""))

    def close_and_destroy(self) -> bool:
        """Close the file (or say why it could not be) and destroy both nodes; False when closing failed."""
        ok = True
        try:
            self.close()
        except Exception as exc:  # noqa: BLE001 - the nodes go anyway
            print(f"recorder: closing the file failed: {exc}", file=sys.stderr)
            ok = False
        self.readers.destroy_node()
        self.destroy_node()
        return ok


def param_value(v):
    """rcl_interfaces/ParameterValue -> Python value."""
    return {1: lambda: v.bool_value, 2: lambda: v.integer_value, 3: lambda: v.double_value,
            4: lambda: v.string_value, 5: lambda: list(v.byte_array_value), 6: lambda: list(v.bool_array_value),
            7: lambda: list(v.integer_array_value), 8: lambda: list(v.double_array_value),
            9: lambda: list(v.string_array_value)}.get(v.type, lambda: None)()


CLOSE_GRACE_S = 8.0   # after SIGINT/SIGTERM: draining and closing the file; below the launcher's 10 s for a recorder


def main(args=None) -> int:
    """Own signal handling: SIGINT/SIGTERM end the spin loop, pending callbacks are drained, the file is closed."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signals = stop_on_signals(grace_s=CLOSE_GRACE_S)
    node = None
    code = 0
    executor = None
    try:
        executor = make_executor()   # the graph's (MERGE_ROS_EXECUTOR): the EventsExecutor by default
        node = Recorder()
        executor.add_node(node)
        while not signals["stop"] and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        node.drain()
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            if executor is not None:
                executor.remove_node(node)
            if not node.close_and_destroy():
                code = code or 1
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
