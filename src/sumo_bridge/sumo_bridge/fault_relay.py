"""fault_relay node: republishes one topic on another, dropping a seeded random fraction of the messages and
delaying the rest (fault injection for tests and merge_faults; no node of the graph needs a code change).

    fault_relay_node --ros-args -p input_topic:=/merge/world_state -p output_topic:=/merge/world_state_faulty \\
        -p drop_fraction:=0.3 -p delay:=0.05 -p delay_jitter:=0.02 -p seed:=1

and start the consumer with ``--ros-args -r /merge/world_state:=/merge/world_state_faulty``.

Messages are relayed as serialized bytes (no Python conversion), so any type works (``type``, default
merge_interfaces/msg/WorldState). Each message is dropped with probability ``drop_fraction`` (random.Random(seed),
so a run's drop pattern repeats); a kept one is published after ``delay`` + uniform(0, ``delay_jitter``) wall seconds
(0: at once). With jitter, later messages can overtake earlier ones (as on a real lossy link). The counts are logged
every ``report_period`` s and at shutdown.

The relay subscribes to its input only once its output has ``min_output_readers`` readers: a message relayed before
its consumer is matched would be lost, and an upstream that waits for its readers before publishing (the bridge's
min_subscribers) so waits for the relay's consumer too.
"""
from __future__ import annotations

import heapq
import importlib
import random
import time
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from merge_world.config import ConfigError, check
from merge_world.ros_io import load_params, run_node, subscribe_when_connected


@dataclass(frozen=True)
class RelayParams:
    input_topic: str = "/merge/world_state"
    output_topic: str = "/merge/world_state_faulty"
    type: str = "merge_interfaces/msg/WorldState"   # pkg/msg/Type of both topics
    drop_fraction: float = 0.0   # probability that a message is dropped
    delay: float = 0.0           # s (wall), fixed delay of every kept message
    delay_jitter: float = 0.0    # s (wall), plus uniform(0, delay_jitter)
    seed: int = 0                # of the drop / jitter random stream
    depth: int = 10              # QoS depth (reliable, keep last), as the graph's topics
    report_period: float = 5.0   # s (wall) between count reports in the log (0: only at shutdown)
    min_output_readers: int = 1  # readers matched on output_topic before the relay subscribes to input_topic

    def __post_init__(self) -> None:
        check(0.0 <= self.drop_fraction <= 1.0, f"drop_fraction must be in [0, 1], got {self.drop_fraction!r}")
        check(self.delay >= 0 and self.delay_jitter >= 0, "delay and delay_jitter must be >= 0")
        check(self.input_topic != self.output_topic, "input_topic and output_topic must differ")
        check(self.depth >= 1, "depth must be >= 1")
        check(self.min_output_readers >= 0, "min_output_readers must be >= 0")
        check(self.type.count("/") == 2, f"type must be pkg/msg/Type, got {self.type!r}")


def import_type(name: str):
    pkg, kind, cls = name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"fault_relay.type: cannot import {name!r} ({exc})") from exc


class FaultRelay(Node):
    def __init__(self) -> None:
        super().__init__("fault_relay")
        self.p = load_params(self, RelayParams)
        msg_type = import_type(self.p.type)
        self.rng = random.Random(self.p.seed)
        self.received = self.dropped = self.forwarded = 0
        self.queue: list[tuple[float, int, bytes]] = []   # (due, seq, data)
        qos = QoSProfile(depth=self.p.depth, reliability=ReliabilityPolicy.RELIABLE)
        # transient local out, as the answers are published (merge_world.ros_io.answer_qos): it serves every reader
        out_qos = QoSProfile(depth=self.p.depth, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub = self.create_publisher(msg_type, self.p.output_topic, out_qos)
        subscribe_when_connected(self, lambda: [] if self.pub.get_subscription_count() >= self.p.min_output_readers
                                 else [f"{self.p.min_output_readers} reader(s) of {self.pub.topic_name}"], msg_type,
                                 self.p.input_topic, self.on_msg, qos, raw=True)
        if self.p.delay > 0 or self.p.delay_jitter > 0:
            self.create_timer(0.002, self.on_timer)
        if self.p.report_period > 0:
            self.create_timer(self.p.report_period, self.report)
        self.get_logger().info(f"relaying {self.p.input_topic} -> {self.p.output_topic} ({self.p.type}): drop "
                               f"{self.p.drop_fraction:.0%}, delay {self.p.delay}s + U(0, {self.p.delay_jitter})s, "
                               f"seed {self.p.seed}")

    def on_msg(self, data: bytes) -> None:
        self.received += 1
        drop = self.rng.random() < self.p.drop_fraction
        delay = self.p.delay + (self.rng.uniform(0.0, self.p.delay_jitter) if self.p.delay_jitter > 0 else 0.0)
        if drop:
            self.dropped += 1
            return
        if delay <= 0:
            self.forward(data)
        else:
            heapq.heappush(self.queue, (time.monotonic() + delay, self.received, data))

    def on_timer(self) -> None:
        now = time.monotonic()
        while self.queue and self.queue[0][0] <= now:
            self.forward(heapq.heappop(self.queue)[2])

    def forward(self, data: bytes) -> None:
        self.pub.publish(data)
        self.forwarded += 1

    def report(self) -> None:
        self.get_logger().info(f"received {self.received}, dropped {self.dropped}, forwarded {self.forwarded}, "
                               f"queued {len(self.queue)}")

    def destroy_node(self) -> None:
        self.report()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(FaultRelay, args)


if __name__ == "__main__":
    raise SystemExit(main())
