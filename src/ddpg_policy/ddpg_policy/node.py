"""ddpg_policy node: the DDPG policy's jerk and its planned trajectory (rolled out n ticks through f-hat) per tick.

In: world_topic (WorldState), route_topic (EgoRoute, latched: the rollout's predicted states need the route's
(x, y), which the observation reads). Out: plan_topic (SpeedProfile, planner "rl", jerk_command = the policy's
action for this tick); with publish_command also command_topic (the RL agent alone). The artefact is loaded with
torch alone; a missing or mismatched artefact stops start-up with a message that names the problem.
"""
from __future__ import annotations

from dataclasses import dataclass

from merge_interfaces.msg import JerkCommand, SpeedProfile, WorldState
from merge_world.config import ConfigError, check, resolve_path
from merge_world.guard import Drops
from merge_world.ros_io import DropReport, RouteInput, WorldInput, guarded, vehicle_model_file_param, load_params, msg_to_snapshot, param, run_node, \
    speed_profile_msg, subscribe_when_connected, answer_qos, input_qos
from merge_world.rollout import policy_rollout
from merge_world.scenes import warmup_snapshot
from merge_world.topics import COMMAND_TOPIC, RL_PLAN_TOPIC, ROUTE_TOPIC, WORLD_TOPIC
from merge_world.vehicle import load_vehicle_model
from rclpy.node import Node

from .artefact import ArtefactError, load_policy


@dataclass(frozen=True)
class PolicyNodeParams:
    model_dir: str = param("package://ddpg_policy/models/heavy",
                           "the deployable artefact folder (actor.pt + metadata.json): package://PKG/PATH, an "
                           "absolute path, or a path relative to the working directory")
    rollout_ticks: int = param(5, "n of Algorithm 1: the planned trajectory's length in ticks", range=(1, 1000))
    publish_command: bool = param(False, "also command the ego with the policy's jerk (the RL agent alone)")
    vehicle_model_file: str = vehicle_model_file_param()
    world_topic: str = param(WORLD_TOPIC, "input: the world state (WorldState)")
    route_topic: str = param(ROUTE_TOPIC, "input, latched: the ego's route (EgoRoute)")
    plan_topic: str = param(RL_PLAN_TOPIC, "output: the policy's rollout (SpeedProfile)")
    command_topic: str = param(COMMAND_TOPIC, "output with publish_command: the jerk command (JerkCommand)")

    def __post_init__(self) -> None:
        check(1 <= self.rollout_ticks <= 1000, "rollout_ticks must be in [1, 1000]")


class PolicyNode(Node):
    def __init__(self) -> None:
        super().__init__("ddpg_policy")
        self.p = load_params(self, PolicyNodeParams)
        model_dir = resolve_path(self.p.model_dir, "ddpg_policy.model_dir")
        try:
            self.policy = load_policy(model_dir)
        except ArtefactError as exc:
            raise ConfigError(f"ddpg_policy.model_dir: {exc}") from exc
        self.vehicle = load_vehicle_model(self.p.vehicle_model_file)
        policy_rollout(warmup_snapshot(), self.policy, self.p.rollout_ticks, self.vehicle)  # JIT caches, first
        self.route = RouteInput(self, self.p.route_topic)
        self.plan_pub = self.create_publisher(SpeedProfile, self.p.plan_topic, answer_qos())
        self.cmd_pub = self.create_publisher(JerkCommand, self.p.command_topic, answer_qos()) \
            if self.p.publish_command else None
        outputs = [p for p in (self.plan_pub, self.cmd_pub) if p is not None]
        self.drops = Drops()
        self.world = WorldInput(self, self.drops, self.route)
        DropReport(self, self.drops)
        subscribe_when_connected(self, lambda: self.route.path is not None
                                 and any(p.get_subscription_count() > 0 for p in outputs),
                                 f"the route and a reader of {' or '.join(p.topic_name for p in outputs)}",
                                 WorldState, self.p.world_topic, guarded(self, self.on_world, self.drops),
                                 input_qos(), raw=True)
        self.get_logger().info(f"policy from {model_dir}")

    def on_world(self, data: bytes) -> None:
        msg = self.world.take(data)
        if msg is None:
            return
        try:
            traj = policy_rollout(msg_to_snapshot(msg, self.route.path), self.policy, self.p.rollout_ticks,
                                  self.vehicle)
        except ValueError as exc:
            self.world.drop((msg.episode_id, msg.tick), f"invalid: {exc}")
            return
        self.plan_pub.publish(speed_profile_msg(msg.header, msg.episode_id, msg.tick, "rl", traj))
        if self.cmd_pub is not None:
            cmd = JerkCommand(episode_id=msg.episode_id, tick=msg.tick, jerk=traj.jerk_command, source="rl",
                              reason="policy")
            cmd.header = msg.header
            self.cmd_pub.publish(cmd)


def main(args=None) -> int:
    return run_node(PolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
