"""st_planner node: plans from every world state and publishes the plan for the same tick.

In:  /merge/world_state (WorldState).  Out: /merge/st_plan (SpeedProfile, planner "st"); with publish_command,
also /merge/jerk_command (the plan's first jerk: the ST agent alone). Service /merge/st_plan_from_state
(PlanFromState): plan from a given, e.g. predicted, state. A world state that fails validation (NaN, negative
speed, duplicate ids, a tick that repeats or runs backwards) is logged and answered with nothing; the node keeps
running and the consumer's deadline fallback takes over.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from merge_interfaces.msg import JerkCommand, SpeedProfile, WorldState
from merge_interfaces.srv import PlanFromState
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from sumo_bridge.config import ConfigError, from_dict
from sumo_bridge.node import COMMAND_TOPIC, WORLD_TOPIC
from sumo_bridge.ros_io import all_params, msg_to_snapshot, run_node, speed_profile_msg, subscribe_when_read

from .config import STPlannerConfig
from .planner import STPlanner
from .scenes import warmup_snapshot

PLAN_TOPIC = "/merge/st_plan"
PLAN_SERVICE = "/merge/st_plan_from_state"


@dataclass(frozen=True)
class STNodeParams:
    plan_topic: str = PLAN_TOPIC
    plan_service: str = PLAN_SERVICE   # PlanFromState: plan from a given (predicted) state
    publish_command: bool = False   # true: also command the ego (the ST agent alone, no supervisor)
    command_topic: str = COMMAND_TOPIC


NODE_KEYS = frozenset(f.name for f in fields(STNodeParams))


def split_params(params: dict) -> tuple[dict, dict]:
    """A planner node's parameters as (node keys: STNodeParams fields, the rest: the planner's config)."""
    return ({k: v for k, v in params.items() if k in NODE_KEYS}, {k: v for k, v in params.items() if k not in NODE_KEYS})


class PlannerNode(Node):
    """The planner side of the interface contract (docs/interface.md), for any planner with a ``plan(snapshot)``
    that returns t, s, v, a, j arrays, feasible, reason, cost and jerk_command: st_planner and gap_planner use it.
    Node parameters are the fields of STNodeParams; every other parameter goes to ``make_planner``."""

    def __init__(self, node_name: str, planner_name: str, make_planner) -> None:
        super().__init__(node_name, automatically_declare_parameters_from_overrides=True)
        node_params, planner_params = split_params(all_params(self))
        self.p = from_dict(STNodeParams, node_params, node_name)
        try:
            self.planner = make_planner(planner_params)
            # one plan of a constructed scene before subscribing: the lazy imports and compiles of a planner's
            # first call (0.7 s for gap_planner) must not make tick 0 miss the supervisor's input deadline
            self.planner.plan(warmup_snapshot())
        except ConfigError:
            raise                  # already names the node and the key
        except ValueError as exc:
            raise ConfigError(f"{node_name}: {exc}") from exc
        self.planner_name = planner_name
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.plan_pub = self.create_publisher(SpeedProfile, self.p.plan_topic, qos)
        self.cmd_pub = self.create_publisher(JerkCommand, self.p.command_topic, qos) if self.p.publish_command else None
        subscribe_when_read(self, [self.plan_pub, self.cmd_pub], WorldState, WORLD_TOPIC, self.on_world, qos)
        self.create_service(PlanFromState, self.p.plan_service, self.on_plan_request)
        self.last = (-1, -1)  # (episode, tick) last planned
        self.rejected = 0

    def plan_msg(self, msg: WorldState) -> SpeedProfile | None:
        try:
            snap = msg_to_snapshot(msg)
            plan = self.planner.plan(snap)
        except ValueError as exc:
            self.rejected += 1
            self.get_logger().error(f"cannot plan episode {msg.episode_id} tick {msg.tick}: {exc}",
                                    throttle_duration_sec=1.0)
            return None
        out = speed_profile_msg(msg.header, msg.episode_id, msg.tick, self.planner_name, plan)
        out.reason = plan.reason or getattr(plan, "source", "")
        return out

    def on_world(self, msg: WorldState) -> None:
        key = (msg.episode_id, msg.tick)
        if msg.episode_id == self.last[0] and msg.tick <= self.last[1]:
            self.rejected += 1
            self.get_logger().warning(f"ignoring repeated or out-of-order tick {msg.tick} (last {self.last[1]})",
                                      throttle_duration_sec=1.0)
            return
        out = self.plan_msg(msg)
        if out is None:
            return
        self.last = key
        self.plan_pub.publish(out)
        if self.cmd_pub is not None:
            cmd = JerkCommand(episode_id=msg.episode_id, tick=msg.tick, jerk=out.jerk_command,
                              source=self.planner_name, reason=out.reason)
            cmd.header = msg.header
            self.cmd_pub.publish(cmd)

    def on_plan_request(self, request: PlanFromState.Request, response: PlanFromState.Response):
        out = self.plan_msg(request.state)
        if out is None:
            response.plan.feasible = False
            response.plan.reason = "invalid world state (see the node's log)"
            response.plan.planner = self.planner_name
        else:
            response.plan = out
        return response


class STPlannerNode(PlannerNode):
    def __init__(self) -> None:
        super().__init__("st_planner", "st", lambda cfg: STPlanner(STPlannerConfig.from_dict(cfg)))


def main(args=None) -> int:
    return run_node(STPlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
