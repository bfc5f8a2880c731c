"""sumo_bridge node: runs the merge simulation, publishes the world each tick, applies the jerk it is sent.

Topics: /merge/route (EgoRoute, latched: the ego's route, once), /merge/world_state (WorldState), /clock,
/merge/episode_result (EpisodeResult) out; /merge/jerk_command (JerkCommand) in; service /merge/reset
(ResetEpisode). Every name is a parameter.

Lockstep (default): tick k is stepped as soon as a valid command for tick k arrives, or when ``command_deadline``
(wall seconds) passes; then the fallback command is applied and counted. Free-running: one tick every
tick / real_time_factor wall seconds with the newest valid command for the current tick, else the fallback.
Fallback command ("brake", the default): the jerk that moves the acceleration towards -fallback_decel within the
jerk limits; ("hold"): zero jerk. A command with NaN/inf jerk, another tick or another episode is rejected, counted
and logged; the bridge keeps running. An applied command whose source is "fallback" (the sender's own fallback, e.g.
the supervisor braking because a planner is missing) is counted as degraded; an episode with any bridge fallback or
degraded command is reported with degraded = true.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from merge_interfaces.msg import EgoRoute, EpisodeResult, JerkCommand, WorldState
from merge_interfaces.srv import ResetEpisode
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from merge_world.config import ConfigError, check
from merge_world.kinematics import braking_jerk
from merge_world.guard import Drops, command_problem
from diagnostic_msgs.msg import DiagnosticArray
from merge_world.ros_io import DURABILITIES, ROUTE_QOS, DropTotals, answer_input, durability_param, guarded, \
    vehicle_model_file_param, load_params, param, route_to_msg, run_node, snapshot_to_msg, to_time
from merge_world.topics import CLOCK_TOPIC, COMMAND_TOPIC, DIAGNOSTICS_TOPIC, RESET_SERVICE, RESULT_TOPIC, ROUTE_TOPIC, \
    WORLD_TOPIC
from merge_world.vehicle import load_vehicle_model

from .scenario import load_scenario, load_traffic_models
from .simulation import MergeSimulation


@dataclass(frozen=True)
class BridgeParams:
    traffic_model: str = param("heavy", "the first episode's traffic model (a key of the traffic file)")
    seed: int = param(0, "episode k of this run uses seed + k", range=(0, 2**62))
    episodes: int = param(0, "> 0: run this many episodes, then exit; 0: wait for reset calls", range=(0, 2**31))
    mode: str = param("lockstep", "lockstep (step when the tick's command arrives) or free_running")
    command_deadline: float = param(0.5, "s wall, lockstep: the fallback applies when no valid command came by then")
    real_time_factor: float = param(1.0, "free_running: sim seconds per wall second")
    fallback: str = param("brake", "the bridge's own command when none came: brake (towards -fallback_decel within "
                                   "the jerk limits) or hold (zero jerk)")
    fallback_decel: float = param(2.0, "m/s^2, the deceleration the brake fallback moves towards")
    start_timeout: float = param(120.0, "s wall to wait for the graph before the first episode; then the bridge exits "
                                        "with an error (a large value waits as long as it takes)", range=(0.1, 1e9))
    min_subscribers: int = param(1, "world-state subscribers to wait for before the first episode")
    min_result_subscribers: int = param(0, "episode-result subscribers to wait for too (merge_run: itself, so "
                                           "that a short first episode's result cannot go out before it is "
                                           "discovered)")
    start_delay: float = param(0.5, "s wall after they appear, for the rest of the graph's discovery")
    scenario_file: str = param("", "episode rules; empty: package://sumo_bridge/config/scenario.yaml")
    traffic_file: str = param("", "a user's traffic models, added to package://sumo_bridge/config/traffic_models.yaml "
                                  "(empty: $MERGE_TRAFFIC_FILE, or none)")
    vehicle_model_file: str = vehicle_model_file_param()
    sensor_model: str = param("", "what the graph sees of the highway cars: a model of "
                              "package://sumo_bridge/config/sensor_models.yaml (perfect, moderate, strong); empty: "
                              "$MERGE_SENSOR_MODEL, else perfect. The episode's metrics keep the truth")
    world_topic: str = param(WORLD_TOPIC, "output: the world state every tick (WorldState)")
    route_topic: str = param(ROUTE_TOPIC, "output, latched: the ego's route (EgoRoute)")
    command_topic: str = param(COMMAND_TOPIC, "input: the ego's jerk per tick (JerkCommand)")
    command_durability: str = durability_param("the command input")
    result_topic: str = param(RESULT_TOPIC, "output: each finished episode's outcome and metrics (EpisodeResult)")
    reset_service: str = param(RESET_SERVICE, "service: start a new episode (ResetEpisode)")

    def __post_init__(self) -> None:
        check(self.mode in ("lockstep", "free_running"), f"mode must be lockstep or free_running, got {self.mode!r}")
        check(self.fallback in ("brake", "hold"), f"fallback must be brake or hold, got {self.fallback!r}")
        check(self.command_durability in DURABILITIES, f"command_durability must be one of "
                                                       f"{', '.join(DURABILITIES)}, got {self.command_durability!r}")
        check(self.command_deadline > 0, "command_deadline must be > 0")
        check(self.real_time_factor > 0, "real_time_factor must be > 0")
        check(self.episodes >= 0 and self.seed >= 0, "episodes and seed must be >= 0")
        check(self.fallback_decel >= 0, "fallback_decel must be >= 0")


class SumoBridge(Node):
    def __init__(self) -> None:
        super().__init__("sumo_bridge")
        self.p = load_params(self, BridgeParams)
        scenario = load_scenario(self.p.scenario_file or None)
        models = load_traffic_models(extra=self.p.traffic_file or None)
        if self.p.traffic_model not in models:
            raise ConfigError(f"sumo_bridge.traffic_model: unknown traffic model {self.p.traffic_model!r}; "
                              f"known: {', '.join(sorted(models))}")
        self.sim = MergeSimulation(scenario, models, load_vehicle_model(self.p.vehicle_model_file),
                                   self.p.sensor_model or None)
        self.traffic = self.p.traffic_model
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # the route first, latched: the nodes that need geometry subscribe to the world state once they have it
        self.route_pub = self.create_publisher(EgoRoute, self.p.route_topic, ROUTE_QOS)
        route = self.sim.route()
        route_msg = route_to_msg(route.path, route.merge_s, route.goal_s)
        route_msg.header.stamp = self.get_clock().now().to_msg()
        self.route_pub.publish(route_msg)
        self.world_pub = self.create_publisher(WorldState, self.p.world_topic, qos)
        self.result_pub = self.create_publisher(EpisodeResult, self.p.result_topic, qos)
        self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, 10)
        self.drops = Drops()
        answer_input(self, JerkCommand, self.p.command_topic, guarded(self, self.on_command, self.drops),
                     self.p.command_durability, "command_durability")
        self.dropped = DropTotals()   # the nodes' dropped inputs, per episode into its result
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, guarded(self, self.dropped.on_diagnostics), 50)
        self.create_service(ResetEpisode, self.p.reset_service, self.on_reset)
        self.exit_code = 0
        self.finished = False        # set when the episodes are done: run_node then ends the process
        self.episodes_done = 0
        self.clock_offset = 0.0      # sim seconds of earlier episodes, so /clock never runs backwards
        self.running = False
        self.waiting_since = 0.0
        self.pending: JerkCommand | None = None   # free-running: the newest valid command for the current tick
        self.reason_counts: dict[str, int] = {}   # applied commands by reason, this episode
        self.started_at = time.monotonic()
        self.ready_since: float | None = None
        self.tick_overheads: list[float] = []
        if self.p.mode == "lockstep":
            self.timer = self.create_timer(0.005, self.on_lockstep_timer)
        else:
            self.timer = self.create_timer(scenario.tick / self.p.real_time_factor, self.on_free_running_timer)
        self.get_logger().info(f"bridge up: {self.p.mode}, traffic {self.traffic}, seed {self.p.seed}, "
                               f"episodes {self.p.episodes or 'unbounded'}")

    # ------------------------------------------------------------------ episodes
    def start_episode(self, traffic: str, seed: int) -> None:
        self.sim.reset(traffic, seed)
        self.reason_counts = {}
        self.dropped.mark()
        self.traffic = traffic
        self.running = True
        self.publish_state()

    def publish_state(self) -> None:
        snap = self.sim.observation    # what the sensor model shows the graph; the metrics keep the truth
        stamp = self.clock_offset + snap.time
        self.clock_pub.publish(Clock(clock=to_time(stamp)))
        self.world_pub.publish(snapshot_to_msg(snap, stamp))
        self.pending = None
        self.waiting_since = time.monotonic()

    def advance(self, cmd: JerkCommand | None) -> None:
        """Step one tick with a valid command for it, or the bridge's fallback when None."""
        reason = "bridge_fallback" if cmd is None else (cmd.reason or cmd.source or "unspecified")
        self.reason_counts[reason] = self.reason_counts.get(reason, 0) + 1
        if cmd is None:
            snap = self.sim.snapshot
            jerk = 0.0 if self.p.fallback == "hold" else braking_jerk(snap.ego.accel, self.p.fallback_decel,
                                                                       snap.dt, self.sim.limits)
            self.sim.metrics.fallback_commands += 1
        else:
            jerk = cmd.jerk
            if cmd.source == "fallback":
                self.sim.metrics.degraded_commands += 1
        res = self.sim.step(jerk)
        if res.done:
            self.finish_episode()
        else:
            self.publish_state()

    def finish_episode(self) -> None:
        m = self.sim.metrics
        snap = self.sim.snapshot
        msg = EpisodeResult(episode_id=m.episode_id, traffic_model=m.traffic_model, seed=m.seed,
                            outcome=int(m.outcome), ticks=m.ticks, time_to_merge=float(m.time_to_merge),
                            mean_abs_jerk=float(m.mean_abs_jerk), min_gap=float(m.min_gap),
                            max_highway_brake=float(m.max_highway_brake), initial_speed=float(m.initial_speed),
                            imposed_max_brake=float(m.imposed.imposed_max_brake),
                            hard_braking_cars=m.imposed.hard_braking_cars,
                            imposed_at_limit=bool(m.imposed.imposed_at_limit),
                            follower_standstill=bool(m.imposed.follower_standstill),
                            fallback_commands=m.fallback_commands, rejected_commands=m.rejected_commands,
                            degraded_commands=m.degraded_commands, degraded=bool(m.degraded),
                            command_reasons=list(self.reason_counts),
                            command_reason_counts=list(self.reason_counts.values()))
        dropped = self.dropped.since_mark()
        msg.dropped_input_reasons, msg.dropped_input_counts = list(dropped), list(dropped.values())
        msg.header.stamp = to_time(self.clock_offset + snap.time)
        self.result_pub.publish(msg)
        self.clock_offset += snap.time + snap.dt
        self.running = False
        self.episodes_done += 1
        self.get_logger().info(
            f"episode {m.episode_id} seed {m.seed} {m.traffic_model}: {m.outcome.name.lower()} "
            f"t={m.ticks * snap.dt:.1f}s mean|jerk|={m.mean_abs_jerk:.3f} fallbacks={m.fallback_commands} "
            f"rejected={m.rejected_commands} degraded={m.degraded_commands}")
        if self.p.episodes and self.episodes_done >= self.p.episodes:
            self.get_logger().info("all episodes done; shutting down")
            self.timer.cancel()
            # a bounded linger so a lost result can still be resent before the writer goes away with the process
            # (not a confirmation: FastDDS acknowledges on its next heartbeat, seconds later, so this mostly times
            # out although the readers have the result)
            self.result_pub.wait_for_all_acked(Duration(seconds=0.5))
            self.finished = True
            return
        if self.p.episodes:
            self.start_episode(self.traffic, self.p.seed + self.episodes_done)

    # ------------------------------------------------------------------ callbacks
    def reject(self, why: str) -> None:
        if self.sim.metrics is not None:
            self.sim.metrics.rejected_commands += 1
        self.get_logger().warning(f"rejected jerk command: {why}", throttle_duration_sec=1.0)

    def on_command(self, msg: JerkCommand) -> None:
        if not self.running:
            return
        snap = self.sim.snapshot
        if msg.episode_id != snap.episode_id or msg.tick != snap.tick:
            # late answers to an earlier tick are normal after a deadline; anything else is a client bug
            self.reject(f"for episode {msg.episode_id} tick {msg.tick}, expected episode {snap.episode_id} "
                        f"tick {snap.tick}")
            return
        why = command_problem(msg)
        if why is not None:
            self.reject(f"{why} from {msg.source!r}")
            return
        if self.p.mode == "lockstep":
            self.tick_overheads.append(time.monotonic() - self.waiting_since)
            self.advance(msg)
        else:
            self.pending = msg

    def on_lockstep_timer(self) -> None:
        if not self.running:
            if self.p.episodes and self.episodes_done == 0 and self.sim.snapshot is None:
                now = time.monotonic()
                ready = (self.count_publishers(self.p.command_topic) > 0
                         # matched readers of our own writers (endpoint matching), not the graph cache's count:
                         # a reader the graph knows of can still miss what is published before it matches
                         and self.world_pub.get_subscription_count() >= self.p.min_subscribers
                         and self.result_pub.get_subscription_count() >= self.p.min_result_subscribers)
                if ready and self.ready_since is None:
                    self.ready_since = now
                elif not ready:
                    self.ready_since = None   # start_delay counts from when the whole graph is there
                if ready and now - self.ready_since >= self.p.start_delay:
                    self.start_episode(self.traffic, self.p.seed)
                elif not ready and now - self.started_at > self.p.start_timeout:
                    # an episode without its graph is all fallback commands: a result of nothing, so none is run
                    self.get_logger().error(
                        f"the graph was not connected within start_timeout ({self.p.start_timeout} s): "
                        f"{self.count_publishers(self.p.command_topic)} writer(s) of {self.p.command_topic} (1 needed), "
                        f"{self.world_pub.get_subscription_count()} of {self.p.min_subscribers} readers of "
                        f"{self.p.world_topic}, {self.result_pub.get_subscription_count()} of "
                        f"{self.p.min_result_subscribers} readers of {self.p.result_topic}; no episode run")
                    self.exit_code, self.finished = 1, True
                    self.timer.cancel()
            return
        if time.monotonic() - self.waiting_since > self.p.command_deadline:
            self.get_logger().warning(f"no valid command for tick {self.sim.snapshot.tick} within "
                                      f"{self.p.command_deadline}s: fallback", throttle_duration_sec=1.0)
            self.advance(None)

    def on_free_running_timer(self) -> None:
        if not self.running:
            if self.p.episodes and self.episodes_done == 0 and self.sim.snapshot is None:
                self.start_episode(self.traffic, self.p.seed)
            return
        self.advance(self.pending)

    def on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response) -> ResetEpisode.Response:
        traffic = request.traffic_model or self.traffic
        if traffic not in self.sim.models:
            response.success = False
            response.message = f"unknown traffic model {traffic!r}; known: {', '.join(sorted(self.sim.models))}"
            return response
        if self.running:  # abandon the episode in progress: it is not reported as a result
            self.clock_offset += self.sim.snapshot.time + self.sim.snapshot.dt
        self.start_episode(traffic, int(request.seed))
        response.success = True
        response.episode_id = self.sim.snapshot.episode_id
        response.message = f"episode {response.episode_id}: {traffic}, seed {request.seed}"
        return response

    def destroy_node(self) -> None:
        self.sim.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(SumoBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
