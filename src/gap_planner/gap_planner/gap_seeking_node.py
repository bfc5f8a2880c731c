"""gap_seeking node: the IDM-style controller (gap_seeking.py) as a drop-in command source.

Subscribes /merge/world_state, publishes /merge/jerk_command for the same tick. It stands in for the planners in
the smallest graph, and shows the contract a replacement planner must meet.
"""
from __future__ import annotations

from dataclasses import dataclass

from merge_interfaces.msg import JerkCommand, WorldState
from rclpy.node import Node

from merge_world.config import from_dict
from merge_world.ros_io import answer_qos, input_qos, load_params, msg_to_snapshot, param, run_node
from merge_world.topics import COMMAND_TOPIC, WORLD_TOPIC

from .gap_seeking import GapSeekingParams, gap_seeking_jerk


@dataclass(frozen=True)
class GapSeekingNodeParams:
    world_topic: str = param(WORLD_TOPIC, "input: the world state (WorldState)")
    command_topic: str = param(COMMAND_TOPIC, "output: the jerk command (JerkCommand)")
    desired_speed: float = param(25.0, "m/s, IDM v0")
    time_gap: float = param(1.2, "s, IDM T")


class GapSeekingNode(Node):
    def __init__(self) -> None:
        super().__init__("gap_seeking")
        self.p = load_params(self, GapSeekingNodeParams)
        self.ctrl = from_dict(GapSeekingParams, {"desired_speed": self.p.desired_speed,
                                                 "time_gap": self.p.time_gap}, "gap_seeking")
        self.pub = self.create_publisher(JerkCommand, self.p.command_topic, answer_qos())
        self.create_subscription(WorldState, self.p.world_topic, self.on_world, input_qos())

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
