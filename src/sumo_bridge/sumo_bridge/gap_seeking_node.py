"""gap_seeking node: the built-in IDM-style controller (controllers.py) as a drop-in command source.

Subscribes /merge/world_state, publishes /merge/jerk_command for the same tick. It stands in for the planners in
the smallest graph, and shows the contract a replacement planner must meet.
"""
from __future__ import annotations

from dataclasses import dataclass

from merge_interfaces.msg import JerkCommand, WorldState
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from .controllers import GapSeekingParams, gap_seeking_jerk
from .config import from_dict
from .node import COMMAND_TOPIC, WORLD_TOPIC
from .ros_io import load_params, msg_to_snapshot, run_node


@dataclass(frozen=True)
class GapSeekingNodeParams:
    command_topic: str = COMMAND_TOPIC
    desired_speed: float = 25.0
    time_gap: float = 1.2


class GapSeekingNode(Node):
    def __init__(self) -> None:
        super().__init__("gap_seeking", automatically_declare_parameters_from_overrides=True)
        self.p = load_params(self, GapSeekingNodeParams)
        self.ctrl = from_dict(GapSeekingParams, {"desired_speed": self.p.desired_speed,
                                                 "time_gap": self.p.time_gap}, "gap_seeking")
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(JerkCommand, self.p.command_topic, qos)
        self.create_subscription(WorldState, WORLD_TOPIC, self.on_world, qos)

    def on_world(self, msg: WorldState) -> None:
        try:
            snap = msg_to_snapshot(msg)
        except ValueError as exc:  # never crash the graph on bad data: the bridge's deadline fallback takes over
            self.get_logger().error(f"ignoring world state: {exc}", throttle_duration_sec=1.0)
            return
        cmd = JerkCommand(episode_id=msg.episode_id, tick=msg.tick, jerk=float(gap_seeking_jerk(snap, self.ctrl)),
                          source="gap_seeking", reason="idm")
        cmd.header = msg.header
        self.pub.publish(cmd)


def main(args=None) -> int:
    return run_node(GapSeekingNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
