"""live_view node: the running merge graph served to Foxglove over its WebSocket protocol (foxglove-sdk), as
foxglove_bridge serves a ROS 2 graph. Connect Foxglove to ws://HOST:PORT (default ws://127.0.0.1:8765) and open
config/merge.foxglove-layout.json (installed to share/merge_live_view/config/).

Channels:
  every graph topic     advertised as found (get_topic_names_and_types every ``discovery_period`` s), raw CDR with
                        its ros2msg schema (merge_world.msg_types), so Foxglove decodes it as it decodes a recording
  ``scene_topic``       foxglove.SceneUpdate: ego, highway cars, route, merge point, the current plans and the
                        supervisor's latest rule (merge_world.scene, the drawing of merge_recorder's scene markers)

What it costs the graph: a DDS subscription exists only while a client subscribes to its channel (checked every
``subscription_period`` s; the scene's inputs while a client watches the scene), every forwarded topic is read best
effort (a best-effort reader never acknowledges, so the graph's writers are never held up by it, and a slow client
loses messages, not the graph's ticks), and at most ``scene_rate`` scenes a second are drawn. With no client it
holds the latched route and nothing else. docs/live_view.md gives the measured cost.

The server binds ``host`` (127.0.0.1: this machine only). Clients may connect, disconnect and reconnect at any time;
a client's subscriptions end with its connection; a latched topic's last message is sent again to a client that
subscribes after it came. Messages carry the wall-clock time at which the live view received them (log time); the
simulation time is in their headers and on /clock. The SDK's own log is rate-limited per kind of message.
"""
from __future__ import annotations

import collections
import fnmatch
import logging
import re
import time
from dataclasses import dataclass

import foxglove
from foxglove.channels import SceneUpdateChannel
from merge_interfaces.msg import MergeDecision, SpeedProfile, WorldState
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy

from merge_world.config import ConfigError
from merge_world.msg_types import MESSAGE_ENCODING, SCHEMA_ENCODING, UnknownType, canonical_type, \
    import_message_type, message_definition
from merge_world.ros_io import RouteInput, load_params, observer_qos, param, run_node
from merge_world.scene import scene_of
from merge_world.topics import DECISION_TOPIC, RL_PLAN_TOPIC, ROUTE_TOPIC, ST_PLAN_TOPIC, WORLD_TOPIC

from .scene_entities import scene_update


@dataclass(frozen=True)
class LiveViewParams:
    host: str = param("127.0.0.1", "address the WebSocket server binds: 127.0.0.1 serves this machine only; "
                                   "0.0.0.0 every interface (anyone who reaches the port sees the graph)")
    port: int = param(8765, "TCP port of the WebSocket server (0: any free port, logged)", range=(0, 65535))
    exclude: list[str] = param(None, "fnmatch patterns of topics not served ('' = none)",
                               default_factory=lambda: [""])
    discovery_period: float = param(0.5, "s (wall) between topic discoveries", range=(0.05, 60.0))
    subscription_period: float = param(0.1, "s (wall) between checks of what the clients watch", range=(0.01, 5.0))
    depth: int = param(10, "queue depth of each subscription (keep last)", range=(1, 10000))
    world_topic: str = param(WORLD_TOPIC, "input of the scene: the world state (WorldState)")
    route_topic: str = param(ROUTE_TOPIC, "input of the scene, latched: the ego's route (EgoRoute)")
    plan_topics: list[str] = param(None, "inputs of the scene: the plans to draw (SpeedProfile)",
                                   default_factory=lambda: [ST_PLAN_TOPIC, RL_PLAN_TOPIC])
    decision_topic: str = param(DECISION_TOPIC, "input of the scene: the supervisor's decisions (MergeDecision)")
    scene_topic: str = param("/live_view/scene", "output channel: the scene (foxglove.SceneUpdate)")
    scene_rate: float = param(20.0, "Hz (wall): at most this many scenes a second are drawn", range=(0.1, 1000.0))
    max_plan_age_ticks: int = param(5, "a plan older than this many ticks of the current episode is not drawn",
                                    range=(0, 1000))
    client_backlog: int = param(1024, "messages queued per client before its oldest are dropped (a client that "
                                      "does not read costs at most this much memory)", range=(16, 100000))


class SameMessageLimit(logging.Filter):
    """At most one log line a ``period`` per kind of message (its text without numbers and addresses), with a count
    of those left out: a client that sends garbage or vanishes mid-send makes the SDK log once per message."""

    def __init__(self, period: float = 2.0) -> None:
        super().__init__()
        self.period, self.next, self.left_out = period, {}, collections.Counter()

    def filter(self, record: logging.LogRecord) -> bool:
        kind = re.sub(r"[0-9a-fA-F.:\[\]]{2,}", "#", record.getMessage())[:120]
        now = time.monotonic()
        if now < self.next.get(kind, 0.0):
            self.left_out[kind] += 1
            return False
        self.next[kind] = now + self.period
        if self.left_out[kind]:
            record.msg, record.args = f"{record.getMessage()} ({self.left_out.pop(kind)} more like it left out)", ()
        return True


def sdk_logging() -> None:
    """The SDK's log (Python logging, WARNING and up) on stderr, rate-limited per kind of message."""
    handler = logging.StreamHandler()
    handler.addFilter(SameMessageLimit())
    handler.setFormatter(logging.Formatter("[%(levelname)s] [live_view] foxglove-sdk: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.WARNING)
    foxglove.set_log_level("WARNING")


class NewSubscriptions(foxglove.ServerListener):
    """The topics clients subscribed to, queued for the executor's thread: the SDK calls this from its own threads,
    which must not touch rclpy (deque.append is thread-safe)."""

    def __init__(self) -> None:
        self.topics: collections.deque[str] = collections.deque()

    def on_subscribe(self, client, channel) -> None:
        self.topics.append(channel.topic)


class LiveView(Node):
    def __init__(self) -> None:
        super().__init__("live_view")
        self.p = load_params(self, LiveViewParams)
        self.fox = foxglove.Context()
        sdk_logging()
        self.new_subscriptions = NewSubscriptions()
        try:
            self.server = foxglove.start_server(name="merge live view", host=self.p.host, port=self.p.port,
                                                context=self.fox, server_listener=self.new_subscriptions,
                                                message_backlog_size=self.p.client_backlog)
        except Exception as exc:  # noqa: BLE001 - the SDK's error types are not part of its API
            raise ConfigError(f"live_view: cannot serve ws://{self.p.host}:{self.p.port}: {exc}") from exc
        self.get_logger().info(f"serving the graph to Foxglove at ws://{self.p.host}:{self.server.port}")
        self.channels: dict[str, foxglove.Channel] = {}     # topic -> its channel, advertised once found
        self.types: dict[str, str] = {}
        self.forwards: dict = {}                            # topic -> raw subscription, while a client watches
        self.latched: dict[str, bytes] = {}                 # topic -> last message, of transient-local topics
        self.skipped: set[str] = set()
        self.scene_channel = SceneUpdateChannel(self.p.scene_topic, context=self.fox)
        self.route = RouteInput(self, self.p.route_topic)
        self.scene_inputs: list = []                        # the scene's subscriptions, while a client watches
        self.plans: dict[str, SpeedProfile | None] = {}
        self.decision: MergeDecision | None = None
        self.next_scene = 0.0
        self.next_discovery = 0.0
        self.create_timer(self.p.subscription_period, self.on_timer)

    # ------------------------------------------------------------------ topics
    def excluded(self, topic: str) -> bool:
        return topic == self.p.scene_topic or any(p and fnmatch.fnmatchcase(topic, p) for p in self.p.exclude)

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in self.skipped or self.excluded(topic):
                continue
            if len(types) != 1:
                self.skip(topic, f"{len(types)} types on the topic ({', '.join(types)})")
                continue
            try:
                type_name = canonical_type(types[0])
                import_message_type(type_name)
                schema = foxglove.Schema(name=type_name, encoding=SCHEMA_ENCODING,
                                         data=message_definition(type_name).encode())
            except UnknownType as exc:
                self.skip(topic, str(exc))
                continue
            self.types[topic] = type_name
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                                    context=self.fox)

    def skip(self, topic: str, why: str) -> None:
        self.skipped.add(topic)
        self.get_logger().warning(f"not serving {topic}: {why}")

    def follow_subscriptions(self) -> None:
        """A DDS subscription for each channel a client watches, none for the others."""
        for topic, channel in self.channels.items():
            watched = channel.has_sinks()
            if watched and topic not in self.forwards:
                qos = observer_qos(self, topic, self.p.depth, best_effort=True)
                if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                    callback = lambda data, t=topic: self.forward_latched(t, data)   # noqa: E731
                else:
                    callback = lambda data, ch=channel: ch.log(data)   # noqa: E731
                self.forwards[topic] = self.create_subscription(import_message_type(self.types[topic]), topic,
                                                                callback, qos, raw=True)
                self.get_logger().info(f"a client watches {topic}: subscribed")
            elif not watched and topic in self.forwards:
                self.destroy_subscription(self.forwards.pop(topic))
                self.get_logger().info(f"no client watches {topic}: unsubscribed")
        watched = self.scene_channel.has_sinks()
        if watched and not self.scene_inputs:
            self.plans = {t: None for t in self.p.plan_topics}
            qos = observer_qos(self, self.p.world_topic, self.p.depth, best_effort=True)
            self.scene_inputs = [self.create_subscription(WorldState, self.p.world_topic, self.on_world, qos),
                                 self.create_subscription(MergeDecision, self.p.decision_topic,
                                                          lambda m: setattr(self, "decision", m), qos)]
            self.scene_inputs += [self.create_subscription(SpeedProfile, t, lambda m, t=t: self.plans.__setitem__(t, m),
                                                           qos) for t in self.p.plan_topics]
            self.get_logger().info(f"a client watches {self.p.scene_topic}: drawing the scene")
        elif not watched and self.scene_inputs:
            for sub in self.scene_inputs:
                self.destroy_subscription(sub)
            self.scene_inputs = []
            self.get_logger().info(f"no client watches {self.p.scene_topic}: not drawing")

    def forward_latched(self, topic: str, data: bytes) -> None:
        self.latched[topic] = data
        self.channels[topic].log(data)

    def replay_latched(self) -> None:
        """A latched topic's last message again for a client that subscribed after it came (the DDS reader, shared
        by every client, got it once); the clients that had it get it twice, which a latched topic allows."""
        while self.new_subscriptions.topics:
            topic = self.new_subscriptions.topics.popleft()
            if topic in self.latched:
                self.channels[topic].log(self.latched[topic])

    def on_timer(self) -> None:
        self.replay_latched()
        now = time.monotonic()
        if now >= self.next_discovery:
            self.next_discovery = now + self.p.discovery_period
            self.discover()
        self.follow_subscriptions()

    # ------------------------------------------------------------------ the scene
    def on_world(self, msg: WorldState) -> None:
        now = time.monotonic()
        if self.route.path is None or now < self.next_scene:
            return
        self.next_scene = now + 1.0 / self.p.scene_rate
        try:
            scene = scene_of(msg, self.plans, self.route.path, self.route.merge_s, self.decision,
                             self.p.max_plan_age_ticks)
            if scene.dropped:
                self.get_logger().warning(f"tick {msg.tick}: {scene.dropped} vehicles or plan points not drawn (not "
                                          f"finite, or beyond the drawing caps)", throttle_duration_sec=2.0)
            self.scene_channel.log(scene_update(scene, time.time_ns()))
        except Exception as exc:  # noqa: BLE001 - a view must never take the graph down, whatever a message holds
            self.get_logger().error(f"cannot draw tick {msg.tick}: {type(exc).__name__}: {exc}",
                                    throttle_duration_sec=2.0)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(LiveView, args)


if __name__ == "__main__":
    raise SystemExit(main())
