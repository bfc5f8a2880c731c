"""merge_supervisor node: Algorithm 1 over the graph, one command per world-state tick.

In: world_topic (WorldState), route_topic (EgoRoute, latched), rl_plan_topic (the policy's rollout, SpeedProfile),
st_plan_topic (the ST plan from the current state); the ST plan from the rollout's terminal state comes from the
planner's PlanFromState service (terminal_plan: service), or from a planner library in this process (terminal_plan:
local: the ``terminal_planner`` plug-in, by default st_planner's, configured from that node's installed parameter
file: the same plan without a DDS round trip per tick).
Out: command_topic (JerkCommand) and decision_topic (MergeDecision: controller and rule).

Only plans that answer a pending (episode, tick) are used; a plan that overtakes its world state is kept for it
(the planners can get the state first). Every tick of every stream the world input follows is decided on its own
(a writer beside the bridge cannot displace the bridge's tick); a newer tick of the same stream supersedes an
undecided older one. Fallbacks, each counted and reported in the decision's
rule: an RL plan marked infeasible (the policy node's traffic switch has no policy for the traffic sensed) -> the
ST plan ("rl_unavailable"; in mode rl, where no ST planner runs, the jerk-limited brake at once); no RL plan by
``input_deadline`` -> the ST plan ("rl_missing"); no ST plan -> a jerk-limited brake towards
-fallback_decel ("st_missing"); the terminal-state service unanswered by the deadline -> treated as unsafe -> ST
("rl_terminal_unanswered"); an infeasible ST plan is still the ST plan (it is the planner's safe braking profile).
mode "st" / "rl" passes one planner's command through the same checks of tick and freshness (the agents alone).
"""
from __future__ import annotations

import collections
import importlib
import time
from dataclasses import dataclass

import numpy as np
from merge_interfaces.msg import JerkCommand, MergeDecision, SpeedProfile, WorldState
from merge_interfaces.srv import PlanFromState
from merge_world.config import ConfigError, check, load_yaml, parse_assignments, resolve_path
from merge_world.guard import Drops, TickSequence, profile_problem
from merge_world.kinematics import braking_jerk
from merge_world.ros_io import ROS_BUILTIN_PARAMS, HealthReport, RouteInput, WorldInput, guarded, vehicle_model_file_param, load_params, msg_to_snapshot, param, \
    run_node, snapshot_to_msg, subscribe_when_connected, no_reader, answer_input, answer_qos, durability_param, input_qos, \
    DURABILITIES
from merge_world.scenes import warmup_snapshot
from merge_world.topics import COMMAND_TOPIC, DECISION_TOPIC, RL_PLAN_TOPIC, ROUTE_TOPIC, ST_PLAN_SERVICE, \
    ST_PLAN_TOPIC, WORLD_TOPIC
from merge_world.vehicle import load_vehicle_model
from rclpy.node import Node

from .algorithm1 import RL_UNAVAILABLE, ProgressLag, Rollout, config_from_params, controller_of, plan_min_centre_clearance, rollout_check, rule_of, \
    terminal_check

EARLY_PLANS_KEPT = 8   # ticks of plans kept that arrived before their world state
TICKS_PENDING = TickSequence.max_streams   # undecided ticks held at once: one per tick stream the world input follows


@dataclass(frozen=True)
class SupervisorNodeParams:
    mode: str = param("combined", "combined (Algorithm 1), st or rl (one planner alone, the same tick checks)")
    rollout_ticks: int = param(5, "n: the RL rollout's length in ticks", range=(1, 1000))
    d_min: float = param(5.1, "m, centre distance below which a state is unsafe (5 m car + 0.1 m)")
    strictly_better: bool = param(True, "the 'ST strictly better' comparison (lines 21-23 of Algorithm 1)")
    courtesy: bool = param(False, "the courtesy check (an extension): a rollout imposing more than courtesy_decel on "
                                  "the highway car behind the ego is not safe enough (false: the paper's Algorithm 1)")
    courtesy_decel: float = param(3.0, "m/s^2, the courtesy check's limit on the deceleration imposed on the car "
                                       "behind")
    liveness: bool = param(False, "the liveness rule (an extension): when the policy's rollouts have fallen behind "
                           "the ST plans by more than liveness_budget over the episode -> ST (rl_too_slow)")
    liveness_ratio: float = param(0.9, "the share of the ST plan's progress the policy's lag is counted against",
                                  range=(0.0, 1.0))
    liveness_budget: float = param(5.0, "m: the policy's progress lag beyond which ST takes over (rl_too_slow)")
    input_deadline: float = param(0.3, "s wall after the world state: then the fallbacks apply")
    fallback_decel: float = param(2.0, "m/s^2, the brake fallback's target deceleration when no ST plan came")
    terminal_plan: str = param("service", "where the ST plan from the rollout's terminal state comes from: service "
                                          "(st_plan_service: any planner behind the contract) or local "
                                          "(terminal_planner in this process: the graph's parameter file sets it)")
    terminal_planner: str = param("st_planner.node:planner_from_params",
                                  "terminal_plan local: MODULE:FUNCTION(params, vehicle_model) -> planner, a "
                                  "plug-in (loaded by name, not a dependency of this package)")
    terminal_planner_params: str = param("package://st_planner/config/st_planner.param.yaml",
                                         "terminal_plan local: the planner node's parameter file ...")
    terminal_planner_node: str = param("st_planner", "... and the node section of it to read (with its /** section)")
    terminal_planner_overrides: list[str] = param(None, "NAME:=VALUE overrides of that file, as the planner node "
                                                        "was given them (merge_run and merge_check forward them)",
                                                  default_factory=list)
    vehicle_model_file: str = vehicle_model_file_param()
    world_topic: str = param(WORLD_TOPIC, "input: the world state (WorldState)")
    route_topic: str = param(ROUTE_TOPIC, "input, latched: the ego's route (EgoRoute)")
    st_plan_topic: str = param(ST_PLAN_TOPIC, "input: the ST plan from the current state (SpeedProfile)")
    st_plan_service: str = param(ST_PLAN_SERVICE, "terminal_plan service: PlanFromState of the planner")
    rl_plan_topic: str = param(RL_PLAN_TOPIC, "input: the policy's rollout (SpeedProfile)")
    plan_durability: str = durability_param("the plan inputs")
    command_topic: str = param(COMMAND_TOPIC, "output: the ego's jerk (JerkCommand)")
    decision_topic: str = param(DECISION_TOPIC, "output: the rule that decided each tick (MergeDecision)")

    def __post_init__(self) -> None:
        check(self.mode in ("combined", "st", "rl"), f"mode must be combined, st or rl, got {self.mode!r}")
        check(self.input_deadline > 0, "input_deadline must be > 0")
        check(self.fallback_decel > 0, f"fallback_decel must be > 0 (a deceleration), got {self.fallback_decel!r}")
        check(self.plan_durability in DURABILITIES, f"plan_durability must be one of {', '.join(DURABILITIES)}, "
                                                    f"got {self.plan_durability!r}")
        check(self.terminal_plan in ("service", "local"), f"terminal_plan must be service or local, got "
                                                          f"{self.terminal_plan!r}")


@dataclass
class Profile:
    """A SpeedProfile message as the arrays Algorithm 1 reads."""
    t: np.ndarray
    s: np.ndarray
    j: np.ndarray
    feasible: bool
    jerk_command: float

    @classmethod
    def from_msg(cls, m: SpeedProfile) -> "Profile":
        return cls(np.asarray(m.t), np.asarray(m.s), np.asarray(m.j), bool(m.feasible), float(m.jerk_command))


@dataclass
class TickInputs:
    world: WorldState
    received: float
    snapshot: object = None
    rl: SpeedProfile | None = None
    st: SpeedProfile | None = None
    waiting_terminal: bool = False
    terminal_request: object = None   # built but not sent yet: the service is not discovered yet
    done: bool = False
    rollout: Rollout | None = None    # rollout_check's answer, once the RL plan came
    terminal_ok: bool | None = None   # terminal_check of the ST plan from x_n (None: not known yet)
    compute_s: float = 0.0            # wall time spent in Algorithm 1 for this tick (not waiting for inputs)
    lag: ProgressLag | None = None    # the liveness rule's progress lag of this tick's stream
    stream: dict | None = None        # the state of this tick's stream in the world input (WorldInput.stream)


def load_terminal_planner(p: SupervisorNodeParams, vehicle):
    """The terminal_planner plug-in, configured from the named node's section of its parameter file."""
    where = "merge_supervisor.terminal_planner"
    module, _, name = p.terminal_planner.partition(":")
    try:
        factory = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ConfigError(f"{where}: cannot load {p.terminal_planner!r} ({exc!r}); install the planner's package "
                          f"or use terminal_plan:=service") from exc
    path = resolve_path(p.terminal_planner_params, "merge_supervisor.terminal_planner_params")
    data = load_yaml(path)
    node = p.terminal_planner_node
    # the sections rcl applies to a node of that name: /** first, then the node's own (plain or fully qualified)
    sections = [data.get(k) for k in ("/**", node, "/" + node)] if isinstance(data, dict) else []
    params = {}
    for section in sections:
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            params.update(section["ros__parameters"])
    if not any(isinstance(s, dict) for s in sections):
        raise ConfigError(f"merge_supervisor.terminal_planner_params: {path} has no {node}.ros__parameters section")
    params.update(parse_assignments(p.terminal_planner_overrides, "merge_supervisor.terminal_planner_overrides"))
    params = {k: v for k, v in params.items() if k not in ROS_BUILTIN_PARAMS and not k.startswith("qos_overrides.")}
    try:
        return factory(params, vehicle)
    except ValueError as exc:
        raise ConfigError(f"merge_supervisor.terminal_planner_params ({path}): {exc}") from exc


class MergeSupervisor(Node):
    def __init__(self) -> None:
        super().__init__("merge_supervisor")
        self.p = load_params(self, SupervisorNodeParams)
        self.vehicle = load_vehicle_model(self.p.vehicle_model_file)
        self.cfg = config_from_params(self.p)
        self.local_planner = load_terminal_planner(self.p, self.vehicle) if self.p.terminal_plan == "local" else None
        self.warm_up()  # before subscribing: the bridge starts once every node listens, so no tick waits on a JIT
        self.cmd_pub = self.create_publisher(JerkCommand, self.p.command_topic, answer_qos())
        self.decision_pub = self.create_publisher(MergeDecision, self.p.decision_topic, answer_qos())
        self.drops = Drops()              # dropped inputs per reason
        self.health = HealthReport(self, self.drops)
        plan_subs = []
        if self.p.mode in ("combined", "st"):
            plan_subs.append(answer_input(self, SpeedProfile, self.p.st_plan_topic, guarded(self, self.on_st, self.drops),
                                          self.p.plan_durability, "plan_durability"))
        if self.p.mode in ("combined", "rl"):
            plan_subs.append(answer_input(self, SpeedProfile, self.p.rl_plan_topic, guarded(self, self.on_rl, self.drops),
                                          self.p.plan_durability, "plan_durability"))
        # the route gives the predicted states their (x, y): only a planner asked over the service may read them
        needs_route = self.p.mode == "combined" and self.p.terminal_plan == "service"
        self.route = RouteInput(self, self.p.route_topic) if needs_route else None
        self.world = WorldInput(self, self.drops, self.route)
        subscribe_when_connected(self, lambda: (["the route"] if self.route is not None and self.route.path is None
                                                else []) + no_reader([self.cmd_pub])
                                 + [f"a writer of {s.topic_name}" for s in plan_subs if s.get_publisher_count() == 0],
                                 WorldState, self.p.world_topic, guarded(self, self.on_world, self.drops), input_qos(),
                                 health=self.health, raw=True)
        self.terminal_client = self.create_client(PlanFromState, self.p.st_plan_service)
        self.pending: dict[tuple[int, int], TickInputs] = {}   # undecided ticks, oldest first
        self.decided: collections.deque = collections.deque(maxlen=TICKS_PENDING)   # the newest decided ticks
        self.early: dict[tuple[int, int], dict[str, SpeedProfile]] = {}   # plans that came before their world state
        self.last_plan_tick: dict[str, int] = {}   # the newest plan's tick per input, for the fallback warnings
        self.create_timer(0.005, guarded(self, self.on_timer, self.drops))

    def warm_up(self) -> None:
        # on the terminal planner's tick (a planner refuses a world state of another tick length)
        snap = warmup_snapshot(getattr(getattr(self.local_planner, "cfg", None), "tick_dt", 0.2))
        states = rollout_check(snap, None, self.cfg, jerks=[0.0] * self.cfg.rollout_ticks, model=self.vehicle).states
        plan_min_centre_clearance(states[-1], np.arange(3) * 0.2, np.array([150.0, 152.0, 154.0]),
                                  self.vehicle.prediction)
        snapshot_to_msg(states[-1])
        if self.local_planner is not None:
            self.local_planner.plan(states[-1])

    # ------------------------------------------------------------------ inputs
    def tick_of(self, m) -> TickInputs | None:
        """The pending tick a message answers, or None."""
        return self.pending.get((m.episode_id, m.tick))

    def drop(self, what: str, msg, why: str) -> None:
        self.drops.add(why)
        self.get_logger().warning(f"dropped {what} episode {msg.episode_id} tick {msg.tick}: {why} "
                                  f"(dropped so far: {self.drops.counts})", throttle_duration_sec=1.0)

    def on_world(self, data: bytes) -> None:
        msg = self.world.take(data)
        if msg is None:
            return
        key = (msg.episode_id, msg.tick)
        superseded = self.pending.pop((msg.episode_id, msg.tick - 1), None)   # its stream's previous tick
        if superseded is not None:
            # undecided when its successor came (a real-time source ticking faster than input_deadline): it gets no
            # command, and the drop says so; in lockstep the bridge waits for the command or its own deadline. (Not
            # its fallback now: a fake copy of the next tick would then make the supervisor brake the bridge's tick.)
            self.drop("tick", superseded.world, f"superseded: the next world state came before its plans and "
                                                f"input_deadline ({self.p.input_deadline:g} s; a source in real time "
                                                f"sets it below its tick period)")
        try:   # after the superseded tick left: its stream holds one undecided tick at most, whatever comes of this
            snap = msg_to_snapshot(msg, self.route.path if self.route else None)
        except ValueError as exc:
            self.world.drop(key, f"invalid: {exc}")
            return
        # the liveness rule's lag is the tick stream's (a new episode, or another writer's stream, starts from 0), and
        # every tick of the stream carries it, also one decided without the rule (no policy fits, a fallback), as
        # the in-process agent keeps one lag per episode
        c = self.pending[key] = TickInputs(msg, time.monotonic(), snap,
                                           lag=self.world.stream_state("liveness_lag", ProgressLag),
                                           stream=self.world.stream)
        while len(self.pending) > TICKS_PENDING:
            # at most one undecided tick per stream followed: the tick that leaves is that of a stream the world
            # input has let go (a burst of fake streams is let go before the bridge's), not the oldest, which a burst
            # of 16 fake streams made the bridge's undecided tick
            gone = next((k for k, p in self.pending.items() if not self.world.follows(p.stream)),
                        next(iter(self.pending)))
            self.drop("tick", self.pending.pop(gone).world, "evicted: its stream was let go for newer streams "
                                                            "before its plans came")
        early = self.early.pop(key, {})
        c.st, c.rl = early.get("st"), early.get("rl")
        self.try_decide(c)

    def on_st(self, msg: SpeedProfile) -> None:
        self.on_plan(msg, "st")

    def on_rl(self, msg: SpeedProfile) -> None:
        self.on_plan(msg, "rl")

    def on_plan(self, msg: SpeedProfile, which: str) -> None:
        # what Algorithm 1 reads: the RL rollout's j[1..n] and s[n]; the ST plan's first samples
        why = profile_problem(msg, self.cfg.rollout_ticks + 1 if which == "rl" else 2)
        if why is not None:
            self.drop(f"{which} plan", msg, why)
            return
        self.last_plan_tick[which] = msg.tick
        c = self.tick_of(msg)
        if c is not None:
            setattr(c, which, msg)
            self.try_decide(c)
        elif (msg.episode_id, msg.tick) not in self.decided:   # a plan of a decided tick came late: unused
            # A plan can overtake the world state it answers (the planners got it first): kept for that tick.
            # Plans of ticks that never come (stale, or another episode's) leave with the oldest entries.
            self.early.setdefault((msg.episode_id, msg.tick), {})[which] = msg
            while len(self.early) > EARLY_PLANS_KEPT:
                self.early.pop(next(iter(self.early)))

    # ------------------------------------------------------------------ decision
    def try_decide(self, c: TickInputs) -> None:
        """Algorithm 1 as its inputs come: the rollout check and the terminal-state plan (lines 1-11) need only the
        world state and the RL plan, so they run while the ST planner is still planning; the ST plan decides
        the rest. The rules and their order are rule_of's, which decide() runs too: the same command, earlier."""
        if c.done:
            return
        if self.p.mode == "st":
            if c.st is not None:
                self.publish(c, c.st.jerk_command, "st", "st_only")
            return
        if c.rl is not None and not c.rl.feasible:   # the policy node has no policy for this traffic
            if self.p.mode == "rl":   # no ST planner runs beside the policy alone: brake within the limits, now
                self.publish(c, braking_jerk(c.snapshot.ego.accel, self.p.fallback_decel, c.snapshot.dt,
                                             self.vehicle.limits), "fallback", RL_UNAVAILABLE)
            elif c.st is not None:    # ST alone
                self.publish(c, c.st.jerk_command, "st", RL_UNAVAILABLE)
            return
        if self.p.mode == "rl":
            if c.rl is not None:
                self.publish(c, c.rl.jerk_command, "rl", "rl_only")
            return
        if c.rl is not None and c.rollout is None:
            self.check_rollout(c)
        t0 = time.perf_counter()
        st = Profile.from_msg(c.st) if c.st is not None and c.rollout is not None else None
        rule = rule_of(c.rollout, c.terminal_ok, st, self.cfg, c.lag)
        if rule is None:
            return   # an input of the next rule has not come yet (a plan, or PlanFromState's answer)
        controller = controller_of(rule)
        self.publish(c, c.rl.jerk_command if controller == "rl" else c.st.jerk_command, controller, rule, t0)

    def check_rollout(self, c: TickInputs) -> None:
        """Lines 1-11: the RL rollout through f-hat and, when it is safe, the ST plan from its terminal state."""
        t0 = time.perf_counter()
        # the rollout starts with the command this node would send (u_0 = jerk_command), then the policy's next
        # commands as its rollout applied them: what is checked is what is commanded
        jerks = [float(c.rl.jerk_command)] + list(c.rl.j[2:self.cfg.rollout_ticks + 1])
        c.rollout = rollout_check(c.snapshot, None, self.cfg, jerks=jerks, model=self.vehicle)
        states = c.rollout.states
        checked = c.rollout.unsafe is None and c.rollout.discourteous is None   # lines 8-11 come next
        if checked and self.local_planner is not None:
            try:
                plan = self.local_planner.plan(states[-1])
            except ValueError as exc:   # a predicted state the planner refuses: treated as unsafe, and counted
                # (the in-process agent never meets one: a planner configured for another tick_dt refuses them all)
                self.drops.add("terminal_refused")
                self.get_logger().error(f"terminal plan refused: {exc} (a tick_dt of the world's other than the "
                                        f"planner's: terminal_planner_overrides)", throttle_duration_sec=1.0)
                plan = None
            except Exception as exc:  # noqa: BLE001 - a planner's bug: unsafe at once, as the service's answer is
                self.drops.add("internal_error")
                self.get_logger().error(f"terminal plan: {type(exc).__name__}: {exc}", throttle_duration_sec=1.0)
                plan = None
            c.terminal_ok = terminal_check(states[-1], plan, self.cfg, self.vehicle.prediction)
        elif checked:
            c.waiting_terminal = True
            c.terminal_request = PlanFromState.Request(state=snapshot_to_msg(states[-1]))
            self.send_terminal_request(c)
        c.compute_s += time.perf_counter() - t0

    def send_terminal_request(self, c: TickInputs) -> None:
        # Service discovery can finish after topic discovery (first ticks, a restarted planner): the request waits
        # for the server until the input deadline instead of being declared unanswered at once, so the decision does
        # not depend on discovery timing.
        if c.done or c.terminal_request is None or not self.terminal_client.service_is_ready():
            return
        key = (c.world.episode_id, c.world.tick)
        fut = self.terminal_client.call_async(c.terminal_request)
        c.terminal_request = None
        fut.add_done_callback(guarded(self, lambda f, key=key: self.on_terminal(f, key), self.drops))

    def on_terminal(self, future, key) -> None:
        c = self.pending.get(key)
        if c is None or c.done:
            return  # answered too late: the tick was already decided (or superseded)
        c.waiting_terminal = False
        t0 = time.perf_counter()
        plan = future.result().plan
        # no plan from x_n (an error answer has no samples, its reason says why): not shown safe, nothing to check
        why = profile_problem(plan, 2) if plan.feasible else None
        if why is not None:   # an unusable answer: the terminal state is not shown safe
            self.drop("terminal plan", c.world, why)
        c.terminal_ok = plan.feasible and why is None and \
            terminal_check(c.rollout[0][-1], Profile.from_msg(plan), self.cfg, self.vehicle.prediction)
        c.compute_s += time.perf_counter() - t0
        self.try_decide(c)

    def on_timer(self) -> None:
        for c in list(self.pending.values()):
            self.send_terminal_request(c)
            if not c.done and time.monotonic() - c.received >= self.p.input_deadline:
                self.fall_back(c)

    def fall_back(self, c: TickInputs) -> None:
        """The input deadline passed: the ST plan when it came, else a jerk-limited brake."""
        missing = [w for w in ("rl", "st") if getattr(c, w) is None and self.p.mode in ("combined", w)]
        self.get_logger().warning(
            f"episode {c.world.episode_id} tick {c.world.tick}: deadline {self.p.input_deadline} s passed without "
            f"{' and '.join(missing) + ' plan' if missing else 'the terminal-state plan'} (newest plan ticks "
            f"{self.last_plan_tick}, early plans held for {sorted(self.early)})", throttle_duration_sec=1.0)
        if c.st is not None:
            self.publish(c, c.st.jerk_command, "st", "rl_terminal_unanswered" if c.waiting_terminal else "rl_missing")
        else:  # nothing safe to follow (and RL never runs unsupervised in combined mode): brake within the limits
            e = c.snapshot.ego
            self.publish(c, braking_jerk(e.accel, self.p.fallback_decel, c.snapshot.dt, self.vehicle.limits),
                         "fallback", "rl_missing" if self.p.mode == "rl" else "st_missing")

    def publish(self, c: TickInputs, jerk: float, controller: str, rule: str, t0: float | None = None) -> None:
        c.done = True
        self.pending.pop((c.world.episode_id, c.world.tick), None)
        self.decided.append((c.world.episode_id, c.world.tick))
        w = c.world
        lim = self.vehicle.limits
        # within the vehicle model's jerk limits, as the rollout check applied it: a consumer other than the bridge
        # (which clips again, to the acceleration and speed limits too) never gets a planner's raw command
        jerk = min(max(float(jerk), lim.jerk_min), lim.jerk_max)
        cmd = JerkCommand(episode_id=w.episode_id, tick=w.tick, jerk=jerk, source=controller, reason=rule)
        cmd.header = w.header
        self.cmd_pub.publish(cmd)
        if t0 is not None:
            c.compute_s += time.perf_counter() - t0
        dec = MergeDecision(episode_id=w.episode_id, tick=w.tick, controller=controller, rule=rule, jerk=float(jerk),
                            decision_time=c.compute_s)
        dec.header = w.header
        self.decision_pub.publish(dec)


def main(args=None) -> int:
    return run_node(MergeSupervisor, args)


if __name__ == "__main__":
    raise SystemExit(main())
