"""ddpg_policy node: the DDPG policy's jerk and its planned trajectory (rolled out n ticks through f-hat) per tick.

In: world_topic (WorldState), route_topic (EgoRoute, latched: the rollout's predicted states need the route's
(x, y), which the observation reads). Out: plan_topic (SpeedProfile, planner "rl", jerk_command = the policy's
action for this tick); with publish_command also command_topic (the RL agent alone). The artefact is loaded with
torch alone; a missing or mismatched artefact stops start-up with a message that names the problem.

With ``switch`` (the traffic-sensing switch, merge_world.traffic_sensing), the node holds every policy of
switch_models and, per tick, runs the one trained on the traffic nearest to what the world states of the episode have
shown; when none fits, its plan says so (feasible false, reason "rl_unavailable: ...", planner "rl") and the
supervisor runs ST alone. The plan's planner field names the policy that made it ("rl:heavy").
"""
from __future__ import annotations

from dataclasses import dataclass

from merge_interfaces.msg import JerkCommand, SpeedProfile, WorldState
from merge_world.config import ConfigError, check, resolve_path
from merge_world.guard import Drops
from merge_world.ros_io import HealthReport, RouteInput, WorldInput, guarded, vehicle_model_file_param, load_params, msg_to_snapshot, param, run_node, \
    speed_profile_msg, subscribe_when_connected, no_reader, answer_qos, input_qos
from merge_world.rollout import policy_rollout
from merge_world.traffic_sensing import NO_POLICY_REASON, SwitchParams, TrafficEstimate
from merge_world.scenes import warmup_snapshot
from merge_world.topics import COMMAND_TOPIC, RL_PLAN_TOPIC, ROUTE_TOPIC, WORLD_TOPIC
from merge_world.vehicle import load_vehicle_model
from rclpy.node import Node

from .artefact import ArtefactError, load_policy
from .switching import SwitchingPolicy


@dataclass(frozen=True)
class PolicyNodeParams:
    model_dir: str = param("package://ddpg_policy/models/heavy",
                           "the deployable artefact folder (actor.pt + metadata.json): package://PKG/PATH, an "
                           "absolute path, or a path relative to the working directory")
    switch: bool = param(False, "choose the policy per tick among switch_models by the traffic sensed (model_dir "
                                "is then unused); none fits -> a plan marked infeasible (rl_unavailable)")
    switch_models: list[str] = param(None, "the artefact folders the switch chooses among (each names its training "
                                           "traffic in metadata.json)", default_factory=list)
    switch_speed_tolerance: float = param(SwitchParams.speed_tolerance, "relative, in (0, 1]: a policy fits sensed "
                                          "speeds within this share of its training speed", range=(0.0, 1.0))
    switch_headway_tolerance: float = param(SwitchParams.headway_tolerance, "s, > 0: a policy fits sensed headways "
                                            "this far beyond its training range", range=(0.0, 10.0))
    switch_min_headways: int = param(SwitchParams.min_headways, "headway samples before any policy is chosen",
                                     range=(1, 100000))
    switch_max_track_residual: float = param(SwitchParams.max_track_residual, "m, > 0: no policy fits when the "
                                             "median track residual (a car's position against its previous "
                                             "state's prediction) exceeds this", range=(0.0, 100.0))
    rollout_ticks: int = param(5, "n of Algorithm 1: the planned trajectory's length in ticks", range=(1, 1000))
    publish_command: bool = param(False, "also command the ego with the policy's jerk (the RL agent alone)")
    vehicle_model_file: str = vehicle_model_file_param()
    world_topic: str = param(WORLD_TOPIC, "input: the world state (WorldState)")
    route_topic: str = param(ROUTE_TOPIC, "input, latched: the ego's route (EgoRoute)")
    plan_topic: str = param(RL_PLAN_TOPIC, "output: the policy's rollout (SpeedProfile)")
    command_topic: str = param(COMMAND_TOPIC, "output with publish_command: the jerk command (JerkCommand)")

    def __post_init__(self) -> None:
        check(1 <= self.rollout_ticks <= 1000, "rollout_ticks must be in [1, 1000]")
        check(not self.switch or len(self.switch_models) > 0, "switch needs switch_models (artefact folders)")
        check(not (self.switch and self.publish_command), "switch with publish_command: the RL agent alone has no "
              "command where no policy fits; run the switch under the supervisor")
        check(0 < self.switch_speed_tolerance <= 1, f"switch_speed_tolerance must be in (0, 1], got "
                                                    f"{self.switch_speed_tolerance}")
        check(self.switch_headway_tolerance > 0, f"switch_headway_tolerance must be > 0, got "
                                                 f"{self.switch_headway_tolerance}")
        check(self.switch_max_track_residual > 0, f"switch_max_track_residual must be > 0, got "
                                                  f"{self.switch_max_track_residual}")

    def switch_params(self) -> SwitchParams:
        return SwitchParams(self.switch_speed_tolerance, self.switch_headway_tolerance, self.switch_min_headways,
                            self.switch_max_track_residual)


class PolicyNode(Node):
    def __init__(self) -> None:
        super().__init__("ddpg_policy")
        self.p = load_params(self, PolicyNodeParams)
        self.switch = None
        try:
            if self.p.switch:
                where = "ddpg_policy.switch_models"
                dirs = [resolve_path(d, where) for d in self.p.switch_models]
                self.switch = SwitchingPolicy(dirs, self.p.switch_params())
                self.policy = next(iter(self.switch.policies.values()))
                source = f"switch among {', '.join(self.switch.policies)}"
            else:
                where = "ddpg_policy.model_dir"
                model_dir = resolve_path(self.p.model_dir, where)
                self.policy = load_policy(model_dir)
                source = str(model_dir)
        except ArtefactError as exc:
            raise ConfigError(f"{where}: {exc}") from exc
        self.vehicle = load_vehicle_model(self.p.vehicle_model_file)
        for policy in (self.switch.policies.values() if self.switch is not None else [self.policy]):
            policy_rollout(warmup_snapshot(), policy, self.p.rollout_ticks, self.vehicle)  # JIT caches, first calls
        self.route = RouteInput(self, self.p.route_topic)
        self.plan_pub = self.create_publisher(SpeedProfile, self.p.plan_topic, answer_qos())
        self.cmd_pub = self.create_publisher(JerkCommand, self.p.command_topic, answer_qos()) \
            if self.p.publish_command else None
        outputs = [p for p in (self.plan_pub, self.cmd_pub) if p is not None]
        self.drops = Drops()
        self.world = WorldInput(self, self.drops, self.route)
        self.health = HealthReport(self, self.drops)
        subscribe_when_connected(self, lambda: (["the route"] if self.route.path is None else [])
                                 + no_reader(outputs), WorldState, self.p.world_topic, guarded(self, self.on_world, self.drops),
                                 input_qos(), health=self.health, raw=True)
        self.get_logger().info(f"policy: {source}")

    def on_world(self, data: bytes) -> None:
        msg = self.world.take(data)
        if msg is None:
            return
        try:
            snap = msg_to_snapshot(msg, self.route.path)
            name, policy = (self.switch.select(snap, self.world.stream_state("traffic_estimate", TrafficEstimate))
                            if self.switch is not None else (None, self.policy))
            traj = policy_rollout(snap, policy or _no_jerk, self.p.rollout_ticks, self.vehicle)
        except ValueError as exc:
            self.world.drop((msg.episode_id, msg.tick), f"invalid: {exc}")
            return
        if policy is None:   # no policy fits the traffic sensed: a plan that says so, for the supervisor to run ST
            est = self.switch.switch.estimate
            traj.feasible = False
            traj.reason = (f"{NO_POLICY_REASON}: no policy fits the traffic sensed (speed {est.speed:.1f} m/s, "
                           f"headway {est.headway:.2f} s, {len(est.headways)} headways, track residual "
                           f"{est.track_residual:.3f} m)")
        planner = "rl" if name is None else f"rl:{name}"
        self.plan_pub.publish(speed_profile_msg(msg.header, msg.episode_id, msg.tick, planner, traj))
        if policy is None:
            return
        if self.cmd_pub is not None:
            cmd = JerkCommand(episode_id=msg.episode_id, tick=msg.tick, jerk=traj.jerk_command, source="rl",
                              reason="policy")
            cmd.header = msg.header
            self.cmd_pub.publish(cmd)


def _no_jerk(snapshot) -> float:
    """The rollout of a plan that no policy made (its samples keep the message well formed; nobody applies them)."""
    return 0.0


def main(args=None) -> int:
    return run_node(PolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
