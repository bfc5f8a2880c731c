"""gap_seeking node: the IDM-style controller (gap_seeking.py) as a drop-in command source.

Subscribes /merge/world_state, publishes /merge/jerk_command for the same tick. It stands in for the planners in
the smallest graph, and shows the contract a command source must meet: every world state goes through the input
guard (merge_world.ros_io.WorldInput: schema, tick sequence), no callback raises out of the executor, and a command
that is not finite is not sent (the bridge's deadline fallback brakes instead). Its parameters are the controller's
(GapSeekingParams, the in-process agent's defaults) and the two topics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from merge_interfaces.msg import JerkCommand, WorldState
from rclpy.node import Node

from merge_world.guard import Drops
from merge_world.ros_io import HealthReport, WorldInput, answer_qos, declare_params, guarded, input_qos, \
    msg_to_snapshot, param, reject_unknown_params, run_node, subscribe_when_read
from merge_world.topics import COMMAND_TOPIC, WORLD_TOPIC

from .gap_seeking import GapSeekingParams, gap_seeking_jerk


@dataclass(frozen=True)
class GapSeekingNodeParams:
    world_topic: str = param(WORLD_TOPIC, "input: the world state (WorldState)")
    command_topic: str = param(COMMAND_TOPIC, "output: the jerk command (JerkCommand)")


class GapSeekingNode(Node):
    def __init__(self) -> None:
        super().__init__("gap_seeking")
        self.p = declare_params(self, GapSeekingNodeParams)
        self.ctrl = declare_params(self, GapSeekingParams)
        reject_unknown_params(self)
        self.pub = self.create_publisher(JerkCommand, self.p.command_topic, answer_qos())
        self.drops = Drops()
        self.world = WorldInput(self, self.drops)
        self.health = HealthReport(self, self.drops)
        subscribe_when_read(self, [self.pub], WorldState, self.p.world_topic,
                            guarded(self, self.on_world, self.drops), input_qos(), health=self.health,
                            raw=True)

    def on_world(self, data: bytes) -> None:
        msg = self.world.take(data)
        if msg is None:
            return
        jerk = command(msg, self.ctrl)
        if jerk is None:
            self.world.drop((msg.episode_id, msg.tick), "non_finite: the controller's jerk")
            return
        cmd = JerkCommand(episode_id=msg.episode_id, tick=msg.tick, jerk=jerk, source="gap_seeking", reason="idm")
        cmd.header = msg.header
        self.pub.publish(cmd)


def command(msg: WorldState, ctrl: GapSeekingParams) -> float | None:
    """The controller's jerk for a guarded world state, or None when it is not a finite number (the IDM terms are
    powers of speed ratios: parameters that pass their checks, a desired speed near 0, can overflow them)."""
    try:
        jerk = float(gap_seeking_jerk(msg_to_snapshot(msg), ctrl))
    except (OverflowError, ZeroDivisionError):
        return None
    return jerk if math.isfinite(jerk) else None


def main(args=None) -> int:
    return run_node(GapSeekingNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
