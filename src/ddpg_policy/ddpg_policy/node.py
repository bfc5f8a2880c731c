"""ddpg_policy node: the DDPG policy's jerk and its planned trajectory (rolled out n ticks through f-hat) per tick.

In: /merge/world_state. Out: /merge/rl_plan (SpeedProfile, planner "rl", jerk_command = the policy's action for this
tick); with publish_command also /merge/jerk_command (the RL agent alone). The artefact is loaded with torch alone;
a missing or mismatched artefact stops start-up with a message that names the problem.
"""
from __future__ import annotations

from dataclasses import dataclass

from merge_interfaces.msg import JerkCommand, SpeedProfile, WorldState
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from sumo_bridge.config import ConfigError, check, repo_root
from sumo_bridge.geometry import route_geometry
from sumo_bridge.network import build_network
from sumo_bridge.node import COMMAND_TOPIC, WORLD_TOPIC
from sumo_bridge.ros_io import load_params, msg_to_snapshot, run_node, speed_profile_msg, subscribe_when_read
from sumo_bridge.scenario import load_scenario

from .artefact import ArtefactError, load_policy
from .rollout import rl_rollout

RL_PLAN_TOPIC = "/merge/rl_plan"


@dataclass(frozen=True)
class PolicyNodeParams:
    model_dir: str = "models/heavy"  # artefact folder (relative paths are relative to the checkout)
    rollout_ticks: int = 5           # n of Algorithm 1
    plan_topic: str = RL_PLAN_TOPIC
    publish_command: bool = False    # true: the RL agent alone commands the ego
    command_topic: str = COMMAND_TOPIC

    def __post_init__(self) -> None:
        check(self.rollout_ticks >= 1, "rollout_ticks must be >= 1")


class PolicyNode(Node):
    def __init__(self) -> None:
        super().__init__("ddpg_policy", automatically_declare_parameters_from_overrides=True)
        self.p = load_params(self, PolicyNodeParams)
        model_dir = repo_root() / self.p.model_dir if not self.p.model_dir.startswith("/") else self.p.model_dir
        try:
            self.policy = load_policy(model_dir)
        except ArtefactError as exc:
            raise ConfigError(f"ddpg_policy.model_dir: {exc}") from exc
        self.path = route_geometry(build_network(), load_scenario()).path
        from st_planner.scenes import warmup_snapshot  # warm up (JIT caches) before subscribing
        rl_rollout(warmup_snapshot(), self.policy, self.p.rollout_ticks)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.plan_pub = self.create_publisher(SpeedProfile, self.p.plan_topic, qos)
        self.cmd_pub = self.create_publisher(JerkCommand, self.p.command_topic, qos) if self.p.publish_command else None
        subscribe_when_read(self, [self.plan_pub, self.cmd_pub], WorldState, WORLD_TOPIC, self.on_world, qos)
        self.get_logger().info(f"policy from {model_dir}")

    def on_world(self, msg: WorldState) -> None:
        try:
            traj = rl_rollout(msg_to_snapshot(msg, self.path), self.policy, self.p.rollout_ticks)
        except ValueError as exc:
            self.get_logger().error(f"ignoring world state {msg.episode_id}/{msg.tick}: {exc}",
                                    throttle_duration_sec=1.0)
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
