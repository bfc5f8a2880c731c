"""The planner side of the interface contract (docs/interface.md) as a node base class: any planner with a
``plan(snapshot)`` that returns t, s, v, a, j arrays, feasible, reason, cost and jerk_command gets its node from it
(st_planner and gap_planner do).

In:  world_topic (WorldState). Out: plan_topic (SpeedProfile); with publish_command, also command_topic (the plan's
first jerk: the planner alone commands the ego). Service plan_service (PlanFromState): plan from a given, e.g.
predicted, state. A world state that fails validation (NaN, negative speed, duplicate ids, a tick that repeats or
runs backwards) is logged and answered with nothing; the node keeps running and the consumer's deadline fallback
takes over.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from merge_interfaces.msg import JerkCommand, SpeedProfile, WorldState
from merge_interfaces.srv import PlanFromState
from rclpy.node import Node

from .config import ConfigError
from .guard import Drops, world_state_problem
from .ros_io import HealthReport, WorldInput, declare_params, vehicle_model_file_param, guarded, msg_to_snapshot, param, reject_unknown_params, speed_profile_msg, \
    subscribe_when_read, answer_qos, input_qos
from .scenes import warmup_snapshot
from .topics import COMMAND_TOPIC, ST_PLAN_SERVICE, ST_PLAN_TOPIC, WORLD_TOPIC
from .vehicle import VehicleModel, load_vehicle_model


@dataclass(frozen=True)
class PlannerNodeParams:
    world_topic: str = param(WORLD_TOPIC, "input: the world state to plan from (WorldState)")
    plan_topic: str = param(ST_PLAN_TOPIC, "output: the plan from each world state (SpeedProfile)")
    plan_service: str = param(ST_PLAN_SERVICE, "service: plan from a given, e.g. predicted, state (PlanFromState)")
    publish_command: bool = param(False, "also command the ego with the plan's first jerk (the planner alone, no "
                                         "supervisor)")
    command_topic: str = param(COMMAND_TOPIC, "output with publish_command: the jerk command (JerkCommand)")
    vehicle_model_file: str = vehicle_model_file_param()


NODE_KEYS = frozenset(f.name for f in fields(PlannerNodeParams))


def vehicle_fields(config_cls, model: VehicleModel) -> dict:
    """The parts of the vehicle model that a planner's config dataclass holds (its fields named like them)."""
    names = {f.name for f in fields(config_cls)}
    return {f.name: getattr(model, f.name) for f in fields(VehicleModel) if f.name in names}


class PlannerNode(Node):
    """Node parameters are the fields of PlannerNodeParams, planner parameters the fields of ``config_cls`` (declared
    alike); ``make_planner(config, vehicle_model)`` builds the planner."""

    def __init__(self, node_name: str, planner_name: str, config_cls, make_planner) -> None:
        super().__init__(node_name)
        self.p = declare_params(self, PlannerNodeParams)
        self.vehicle = load_vehicle_model(self.p.vehicle_model_file)
        config = declare_params(self, config_cls, fixed=vehicle_fields(config_cls, self.vehicle))
        reject_unknown_params(self)
        try:
            self.planner = make_planner(config, self.vehicle)
            # one plan of a constructed scene before subscribing: the lazy imports and compiles of a planner's
            # first call (0.7 s for gap_planner) must not make tick 0 miss the supervisor's input deadline
            self.planner.plan(warmup_snapshot(getattr(config, "tick_dt", 0.2)))   # on the planner's own tick
        except ConfigError:
            raise                  # already names the node and the key
        except (ValueError, ArithmeticError) as exc:   # the warm-up: parameters the planner cannot plan with
            raise ConfigError(f"{node_name}: {type(exc).__name__}: {exc}") from exc
        self.planner_name = planner_name
        self.plan_pub = self.create_publisher(SpeedProfile, self.p.plan_topic, answer_qos())
        self.cmd_pub = self.create_publisher(JerkCommand, self.p.command_topic, answer_qos()) \
            if self.p.publish_command else None
        self.drops = Drops()              # dropped world states (and service requests) per reason
        self.world = WorldInput(self, self.drops)
        self.health = HealthReport(self, self.drops)
        subscribe_when_read(self, [self.plan_pub, self.cmd_pub], WorldState, self.p.world_topic,
                            guarded(self, self.on_world, self.drops), input_qos(), health=self.health,
                            raw=True)
        self.create_service(PlanFromState, self.p.plan_service, self.on_plan_request)
        self.plan_request = guarded(self, self.plan_msg, self.drops)   # a planner's exception: an infeasible answer

    def plan_msg(self, msg: WorldState, checked: bool = False) -> SpeedProfile | str:
        """The plan from ``msg``, or the reason (a str, the drop's) when the state or the planner refuses it."""
        why = None if checked else world_state_problem(msg, sensed=False)   # a service request: a predicted state
        if why is None:
            try:
                plan = self.planner.plan(msg_to_snapshot(msg))
            except ValueError as exc:
                why = f"invalid: {exc}"
        if why is not None:
            self.world.drop((msg.episode_id, msg.tick), why)
            return why
        out = speed_profile_msg(msg.header, msg.episode_id, msg.tick, self.planner_name, plan)
        out.reason = plan.reason or getattr(plan, "source", "")
        return out

    def on_world(self, data: bytes) -> None:
        msg = self.world.take(data)
        if msg is None:
            return
        out = self.plan_msg(msg, checked=True)
        if isinstance(out, str):
            return
        self.plan_pub.publish(out)
        if self.cmd_pub is not None:
            cmd = JerkCommand(episode_id=msg.episode_id, tick=msg.tick, jerk=out.jerk_command,
                              source=self.planner_name, reason=out.reason)
            cmd.header = msg.header
            self.cmd_pub.publish(cmd)

    def on_plan_request(self, request: PlanFromState.Request, response: PlanFromState.Response):
        out = self.plan_request(request.state)   # None: the planner raised (guarded() logged and counted it)
        if out is None or isinstance(out, str):  # no plan from that state: infeasible, no samples, the reason
            state = request.state
            response.plan = SpeedProfile(header=state.header, episode_id=state.episode_id, tick=state.tick,
                                         planner=self.planner_name, feasible=False,
                                         reason=out if out is not None
                                         else "internal_error: the planner raised (see the node's log)")
        else:
            response.plan = out
        return response
