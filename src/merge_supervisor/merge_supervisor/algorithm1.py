"""Algorithm 1 of the paper: the ST planner supervising the RL policy, one decision per tick.

1. Roll the policy out n ticks through the prediction model f-hat: u_{i-1} = pi(x_{i-1}), x_i = f-hat(x_{i-1}, u_{i-1});
   if any x_i is unsafe -> ST ("rl_rollout_unsafe").
2. Plan ST from the rollout's terminal state x_n; if that plan is infeasible or unsafe -> ST ("rl_terminal_unsafe").
3. Plan ST from the current state x_0; k = min(n, ST horizon in ticks); compare the mean absolute jerk and the distance
   travelled over the first k ticks: RL stands still (d_RL = 0) -> ST ("rl_standing_still"); with the strictly-better
   test, d_RL < d_ST and j_RL > j_ST -> ST ("st_strictly_better"); otherwise RL ("rl_safe").

Liveness (an extension; ``liveness = False`` is the paper's Algorithm 1): the comparison keeps the policy for its
smoothness only while it does not fall behind what ST offers. The paper's rules let a policy that crawls smoothly keep
the ego for as long as its rollouts are safe (RL stands still only at d_RL = 0, and ST is strictly better only where
RL also jerks more), which in traffic slower than any the policy was trained on ends far later than ST, or in a
timeout that ST alone avoids. The supervisor therefore keeps, per episode, the policy's progress lag: on every tick
that reaches the comparison, lag <- max(0, lag + (liveness_ratio d_ST - d_RL) / k), the distance per tick by which
the rollout falls short of (that share of) the ST plan's over the same k ticks; when the lag exceeds liveness_budget
metres -> ST ("rl_too_slow"), until the policy's rollouts make up the difference. A policy that is behind ST on some
ticks and ahead on others (the paper's traffic) keeps a lag near 0 and the ego; one that is behind on every tick
hands over once it has given up the budget. (Checked after standing still; the lag counts that tick too.)

Courtesy (an extension; ``courtesy = False`` is the paper's Algorithm 1): a rollout state x_i in which the ego
imposes more than ``courtesy_decel`` on the highway car behind it (merge_world.courtesy, the follower's reaction
of the shared vehicle model; a car beside the ego imposes an infinite one) is not safe enough either -> ST
("rl_rollout_discourteous"), checked after safety. IsUnsafe and the terminal clearance stay the paper's: every car,
followers included, none of which f-hat makes react.

Traffic sensing (an extension): the agent may switch between policies trained on different traffic
(merge_world.traffic_sensing); when none fits the traffic sensed, there is no policy to supervise -> ST
("rl_unavailable"; in the graph, an RL plan that declares itself infeasible).

IsUnsafe(d_min, x): some car on the ego's route is closer than d_min, measured centre to centre for full-length cars:
the route bumper gap (world.route_gap) < d_min - (L_ego + L_car) / 2. With 5 m cars and d_min = 5.1 this is a bumper
gap below 0.1 m, as in the paper. The steps are split (rollout_check / terminal_check / compare) so the node can run
step 2 through a planner service and the in-process agent through a direct call, with the same rules.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Callable, NamedTuple

import numpy as np

from merge_world.config import check, from_dict
from merge_world.courtesy import follower_reaction
from merge_world.prediction import PredictionParams, predict_obstacles, rollout_world
from merge_world.world import (WorldSnapshot, car_columns, centre_clearance, is_unsafe,  # noqa: F401
                               min_centre_clearance, validate_snapshot)


RL_UNAVAILABLE = "rl_unavailable"   # the rule when there is no policy to supervise (traffic sensing)


@dataclass(frozen=True)
class SupervisorConfig:
    rollout_ticks: int = 5          # n: RL rollout length (the authors' code: 5 ticks = 1 s)
    d_min: float = 5.1              # m, centre distance (5 m car + 0.1 m)
    strictly_better: bool = True    # lines 21-23 of Algorithm 1
    standing_still_eps: float = 1e-6  # m: d_RL at or below this counts as "= 0"
    courtesy: bool = False          # the courtesy check (an extension; False: the paper's Algorithm 1)
    courtesy_decel: float = 3.0     # m/s^2: a rollout imposing more on the car behind is not safe enough
    liveness: bool = False          # the liveness rule (an extension; False: the paper's Algorithm 1)
    liveness_ratio: float = 0.9     # the share of the ST plan's progress the policy's lag is counted against
    liveness_budget: float = 5.0    # m: the lag beyond which ST takes over ("rl_too_slow")

    def __post_init__(self) -> None:
        check(1 <= self.rollout_ticks <= 1000, "rollout_ticks must be in [1, 1000]")
        check(self.d_min >= 0, "d_min must be >= 0")
        check(self.courtesy_decel > 0, "courtesy_decel must be > 0")
        check(0 < self.liveness_ratio <= 1, "liveness_ratio must be in (0, 1]")
        check(self.liveness_budget >= 0, "liveness_budget must be >= 0")


def config_from_params(params) -> SupervisorConfig:
    """Algorithm 1's configuration from the merge_supervisor node's parameters (a mapping, or the node's params
    dataclass): the node and the in-process agent read the same file through this."""
    get = params.get if isinstance(params, dict) else lambda k, d=None: getattr(params, k, d)
    return from_dict(SupervisorConfig, {f.name: get(f.name) for f in fields(SupervisorConfig)
                                        if get(f.name) is not None}, "merge_supervisor")


class ProgressLag:
    """The liveness rule's state for one episode: how far (m) the policy has fallen behind what ST offered, and
    whether it is behind: from when the lag passes the budget until the policy's rollouts have made all of it up."""

    def __init__(self) -> None:
        self.value = 0.0
        self.behind = False

    def reset(self) -> None:
        self.value = 0.0
        self.behind = False

    def update(self, d_rl: float, d_st: float, k: int, ratio: float, budget: float) -> bool:
        self.value = max(0.0, self.value + (ratio * d_st - d_rl) / k)
        if self.value > budget:
            self.behind = True
        elif self.value == 0.0:
            self.behind = False
        return self.behind


class Rollout(NamedTuple):
    """rollout_check's answer: the states x_0..x_i, the commands, the applied jerks, the first unsafe step (None if
    safe), and the first discourteous step of a safe rollout (None if courteous or the check is off)."""
    states: list
    commands: list
    applied: list
    unsafe: int | None
    discourteous: int | None = None


@dataclass
class Decision:
    controller: str                 # "rl" or "st"
    rule: str                       # which rule fired (see the module docstring)
    jerk: float                     # m/s^3, the command
    rl_jerks: list[float] = field(default_factory=list)   # the rollout's commands u_0..u_{n-1}
    rl_states: list[WorldSnapshot] = field(default_factory=list)  # x_0..x_n (or up to the unsafe state)
    unsafe_tick: int | None = None  # rollout step i at which x_i was unsafe
    st_plan: object | None = None   # the ST plan from x_0
    decision_time: float = 0.0      # s


def plan_min_centre_clearance(snap: WorldSnapshot, times: np.ndarray, s_abs: np.ndarray,
                              prediction: PredictionParams = PredictionParams(), predicted=None) -> float:
    """Centre distance between a planned ego trajectory (s_abs at times from now) and the cars predicted by f-hat.
    ``predicted``: (fronts at ``times``, lengths), f-hat's prediction from ``snap`` already made (the plan's)."""
    if len(car_columns(snap)[0]) == 0:
        return math.inf
    if predicted is not None:
        S, L = predicted
    else:
        S, _, L = predict_obstacles(snap, times, prediction)
    return centre_clearance(np.ascontiguousarray(S, dtype=np.float64), np.asarray(L, dtype=np.float64),
                            np.asarray(s_abs, dtype=np.float64), float(snap.ego.length), float(snap.merge_s))


def rollout_check(x0: WorldSnapshot, policy: Callable[[WorldSnapshot], float], cfg: SupervisorConfig,
                  jerks: list[float] | None = None, model=None) -> Rollout:
    """Lines 1-7: states x_0..x_i, the commands, the applied jerks, and the first unsafe step (None if safe); with
    the courtesy check on, the first step of a safe rollout that imposes more than courtesy_decel.

    With ``jerks`` given (the RL node's published rollout) the policy is not called: the states are rebuilt with
    f-hat from those commands, which is what the policy node itself computed. ``model``: the vehicle model (the
    ego's limits and f-hat; default the paper's).
    """
    jerk_of = (lambda i, x: jerks[i]) if jerks is not None else (lambda i, x: policy(x))
    states, commands, applied, unsafe = rollout_world(x0, cfg.rollout_ticks, jerk_of, x0.dt, model,
                                                      stop_when=lambda x: is_unsafe(x, cfg.d_min))
    if unsafe:
        return Rollout(states, commands, applied, len(commands))
    discourteous = None
    if cfg.courtesy:
        if model is None:
            from merge_world.vehicle import PAPER_MODEL as model
        reaction = follower_reaction(model.follower)
        discourteous = next((i for i, x in enumerate(states[1:], 1)
                             if reaction.of_snapshot(x) > cfg.courtesy_decel), None)
    return Rollout(states, commands, applied, None, discourteous)


def terminal_check(xn: WorldSnapshot, plan, cfg: SupervisorConfig,
                   prediction: PredictionParams = PredictionParams()) -> bool:
    """Lines 8-11: True when the ST plan from x_n is feasible and keeps d_min along its whole horizon."""
    if plan is None or not plan.feasible:
        return False
    made = getattr(plan, "predicted", None)   # the ST planner's own f-hat prediction from x_n, when it is this one
    predicted = made[:2] if made is not None and made[2] == prediction else None
    return plan_min_centre_clearance(xn, np.asarray(plan.t), np.asarray(plan.s), prediction, predicted) >= cfg.d_min


def compare(states: list[WorldSnapshot], applied: list[float], st_plan, cfg: SupervisorConfig,
            lag: ProgressLag | None = None) -> str:
    """Lines 12-25: the rule that decides between a safe RL rollout and the ST plan from x_0 (and, with liveness on,
    the liveness rule between standing still and strictly better, updating the episode's ``lag``)."""
    k = min(cfg.rollout_ticks, len(st_plan.t) - 1, len(states) - 1)
    j_st = float(np.mean(np.abs(np.asarray(st_plan.j[1:k + 1]))))
    j_rl = float(np.mean(np.abs(np.asarray(applied[:k]))))
    d_st = float(st_plan.s[k] - st_plan.s[0])
    d_rl = states[k].ego.s - states[0].ego.s
    behind = cfg.liveness and lag is not None and \
        lag.update(d_rl, d_st, max(k, 1), cfg.liveness_ratio, cfg.liveness_budget)
    if d_rl <= cfg.standing_still_eps:
        return "rl_standing_still"
    if behind:
        return "rl_too_slow"
    if cfg.strictly_better and d_rl < d_st and j_rl > j_st:
        return "st_strictly_better"
    return "rl_safe"


def rule_of(rollout: Rollout | None, terminal_ok: bool | None, st_plan, cfg: SupervisorConfig,
            lag: ProgressLag | None = None) -> str | None:
    """The rules of Algorithm 1 in their order, over what is known of a tick so far: ``rollout`` is rollout_check's
    Rollout, ``terminal_ok`` terminal_check's verdict on the ST plan from x_n,
    ``st_plan`` the ST plan from x_0, ``lag`` the episode's ProgressLag (liveness; updated when the comparison
    runs). None while an input that the next rule reads is not known yet. The one
    implementation of the rule order: decide() calls it with everything known, the node as its inputs arrive."""
    if rollout is None or st_plan is None:
        return None
    if rollout.unsafe is not None:
        return "rl_rollout_unsafe"
    if rollout.discourteous is not None:
        return "rl_rollout_discourteous"
    if terminal_ok is None:
        return None
    if not terminal_ok:
        return "rl_terminal_unsafe"
    return compare(rollout.states, rollout.applied, st_plan, cfg, lag)


def controller_of(rule: str) -> str:
    """Whose command a rule sends: the policy's for rl_safe, the ST plan's otherwise."""
    return "rl" if rule == "rl_safe" else "st"


def decide(x0: WorldSnapshot, policy: Callable[[WorldSnapshot], float] | None, st_plan_from: Callable[[WorldSnapshot], object],
           cfg: SupervisorConfig = SupervisorConfig(), model=None, lag: ProgressLag | None = None) -> Decision:
    """Algorithm 1 in one process: ``policy(x) -> jerk`` (None: no policy fits the traffic, ST alone), ``st_plan_from(x) -> Plan`` (t, s, j, feasible, jerk_command);
    ``model``: the vehicle model (default the paper's); ``lag``: the episode's ProgressLag (the liveness rule; None:
    a lag of 0 every tick). The planner plans from x_n (a safe rollout only), then from x_0."""
    t0 = time.perf_counter()
    validate_snapshot(x0)   # once: the planner does not check it again, nor the rollout's states built from it
    if policy is None:      # no policy for this traffic: ST alone
        st0 = st_plan_from(x0)
        return Decision("st", RL_UNAVAILABLE, float(st0.jerk_command), st_plan=st0,
                        decision_time=time.perf_counter() - t0)
    rollout = states, commands, _, unsafe, discourteous = rollout_check(x0, policy, cfg, model=model)
    prediction = model.prediction if model is not None else PredictionParams()
    terminal_ok = None if unsafe is not None or discourteous is not None else \
        terminal_check(states[-1], st_plan_from(states[-1]), cfg, prediction)
    st0 = st_plan_from(x0)
    rule = rule_of(rollout, terminal_ok, st0, cfg, lag if lag is not None else ProgressLag())
    controller = controller_of(rule)
    jerk = commands[0] if controller == "rl" else float(st0.jerk_command)
    return Decision(controller, rule, jerk, commands, states, unsafe, st0, time.perf_counter() - t0)
