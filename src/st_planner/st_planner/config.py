"""Configuration of the S-T speed planner (values from the paper, section "Implementation details").

Lattice: 0.3 s x 0.05 m, horizon 5 s (ceil(5 / 0.3) = 17 steps, so 18 layers t = 0 .. 5.1 s), 150 m.
Cost weights: w1 = 1e7 (inside d_c), w2 = 10 (w2 / d outside d_c), w3 = 0.5 ((v - v*)^2), w4 = 10 (a^2), w5 = 10 (j^2),
v* = 30 m/s, d_c = 5 m. The QP output grid is the simulator tick (0.2 s).
The limits (v in [0, 30] m/s, a in [-6, 4.5] m/s^2, j in [-5, 5] m/s^3) and the prediction model's parameters are
not the planner's own: they are the shared vehicle model's (merge_world.vehicle), which the node and the tools
put into ``limits``, ``prediction`` and ``follower``.

Courtesy (beyond the paper; ``courtesy: false``, the default, is the paper's planner): the lattice step into a node in
the conflict area
costs w_courtesy * (b - courtesy_comfortable_decel)^2 for the deceleration b it imposes on the car behind
(merge_world.courtesy), read up to courtesy_limit_decel, plus w_courtesy_limit once b exceeds it; the cars behind
the ego are its followers, not obstacles; and the QP keeps the ego before the conflict area for as long as the
lattice path waits there (``hold_before_conflict``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from merge_world.config import param
from merge_world.courtesy import FollowerModel
from merge_world.kinematics import EgoLimits
from merge_world.prediction import PredictionParams


@dataclass(frozen=True)
class STPlannerConfig:
    # lattice
    lattice_dt: float = param(0.3, "s, the S-T lattice's time step (the paper: 0.3)")
    ds: float = param(0.05, "m, the lattice's distance step (the paper: 0.05)")
    horizon: float = param(5.0, "s, the planning horizon (layers: ceil(horizon / lattice_dt) + 1)")
    s_max: float = param(150.0, "m, the lattice's extent along the route from the ego")
    # cost
    w1: float = param(1e7, "cost of a node closer than d_c to a car (the paper's w1)")
    w2: float = param(10.0, "cost w2 / d of a node at bumper distance d >= d_c from the nearest car")
    w3: float = param(0.5, "weight of (v - v_star)^2, per (m/s)^2")
    w4: float = param(10.0, "weight of a^2, per (m/s^2)^2")
    w5: float = param(10.0, "weight of j^2, per (m/s^3)^2")
    v_star: float = param(30.0, "m/s, the reference speed of the w3 term")
    d_c: float = param(5.0, "m, the bumper distance below which w1 applies")
    # courtesy (an extension; off: the paper's cost). The weights, chosen on validation seeds (docs/courtesy.md),
    # act only with courtesy on.
    courtesy: bool = param(False, "the cars behind the ego react to it and what the plan imposes on them is a cost "
                                  "(beyond the paper; docs/courtesy.md)")
    w_courtesy: float = param(10.0, "per (m/s^2)^2 of imposed deceleration above courtesy_comfortable_decel")
    courtesy_comfortable_decel: float = param(2.5, "m/s^2 the follower may be asked to brake without cost (the "
                                                   "imposed-braking metric counts beyond 3)")
    w_courtesy_limit: float = param(30.0, "added once the imposed deceleration exceeds courtesy_limit_decel")
    courtesy_limit_decel: float = param(6.0, "m/s^2, the follower's braking limit")
    hold_before_conflict: bool = param(True, "with courtesy, the QP stays before the conflict area while the "
                                             "lattice path does")
    # output grid / QP
    tick_dt: float = param(0.2, "s, the plan's output grid: the world state's dt must equal it")
    qp_jerk_weight: float = param(1e-2, "QP: weight of jerk^2 against the squared tracking error of the DP path "
                                        "(m^2)")
    qp_limit_margin: float = param(1e-3, "QP: its speed, acceleration and jerk bounds are tightened by this much "
                                         "(absorbs the solver's tolerance)")
    qp_corridor_margin: float = param(0.15, "m, QP: the bumper gap its corridor keeps (more than the 0.1 m "
                                            "Algorithm 1's d_min leaves)")
    qp_eps_abs: float = param(1e-6, "QP: OSQP's absolute tolerance")
    qp_eps_rel: float = param(1e-6, "QP: OSQP's relative tolerance")
    qp_max_iter: int = param(4000, "QP: OSQP's iteration cap (its result is then checked like any other)")
    qp_polish: bool = param(True, "QP: OSQP's solution polishing")
    qp_rho: float = param(0.1, "QP: the ADMM step size each solve starts from (OSQP's default)")
    qp_adaptive_rho_interval: int = param(25, "QP: adapt rho every this many ADMM iterations (0: fixed rho); an "
                                              "iteration count, not OSQP's wall-time rule, so a plan stays "
                                              "deterministic")
    # search
    exact_fallback: bool = param(True, "run the exact feasibility search when the fast DP finds no path")
    exact_max_expansions: int = param(50_000_000, "the exact search's budget in node expansions (then: braking "
                                                  "fallback, feasible false)")
    validation_tol: float = param(1e-6, "tolerance of the final check of a plan against the limits")
    warmup: bool = param(True, "compile the kernels and plan once at construction, so the first tick is not slow")
    # the shared vehicle model's parts (merge_world.vehicle): not planner parameters
    limits: EgoLimits = field(default_factory=EgoLimits)
    prediction: PredictionParams = field(default_factory=PredictionParams)
    follower: FollowerModel = field(default_factory=FollowerModel)

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, (bool, EgoLimits, PredictionParams, FollowerModel)):
                continue
            if not isinstance(val, (int, float)) or not math.isfinite(val):
                raise ValueError(f"config field {f.name!r} must be a finite number, got {val!r}")
            if f.type in (int, "int") and not float(val).is_integer():
                raise ValueError(f"config field {f.name!r} must be an integer, got {val!r}")
        positive = ("lattice_dt", "ds", "horizon", "s_max", "tick_dt", "d_c",
                    "qp_eps_abs", "qp_eps_rel", "qp_max_iter", "qp_rho", "exact_max_expansions", "validation_tol")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"config field {name!r} must be > 0, got {getattr(self, name)!r}")
        nonneg = ("w1", "w2", "w3", "w4", "w5", "w_courtesy", "w_courtesy_limit", "qp_jerk_weight",
                  "qp_limit_margin",
                  "qp_corridor_margin", "qp_adaptive_rho_interval")
        for name in nonneg:
            if getattr(self, name) < 0:
                raise ValueError(f"config field {name!r} must be >= 0, got {getattr(self, name)!r}")
        if not 0 < self.courtesy_comfortable_decel <= self.courtesy_limit_decel:
            raise ValueError("config: need 0 < courtesy_comfortable_decel <= courtesy_limit_decel")
        if self.s_max < self.ds:
            raise ValueError("config: s_max must be >= ds")
        if self.n_ticks < 1:
            raise ValueError("config: horizon must cover at least one tick")
        if self.tick_dt * self.n_ticks > self.t_max + 1e-9:
            raise ValueError("config: the tick grid must not outrun the lattice horizon")
        m = 2 * self.qp_limit_margin
        if m >= self.a_max - self.a_min or m >= self.j_max - self.j_min or m >= self.v_max - self.v_min:
            raise ValueError("config: qp_limit_margin too large for the limits")

    # derived sizes
    @property
    def n_steps(self) -> int:
        """Lattice steps: ceil(horizon / lattice_dt) (17 for the paper)."""
        return int(math.ceil(self.horizon / self.lattice_dt - 1e-9))

    @property
    def n_layers(self) -> int:
        return self.n_steps + 1

    @property
    def t_max(self) -> float:
        return self.n_steps * self.lattice_dt

    @property
    def n_cells(self) -> int:
        return int(round(self.s_max / self.ds)) + 1

    @property
    def n_ticks(self) -> int:
        """QP steps after the current tick: round(horizon / tick_dt) (25 for the paper)."""
        return int(round(self.horizon / self.tick_dt))

    # the limits under the lattice's names (derived from ``limits``, the one source)
    @property
    def v_min(self) -> float:
        return self.limits.speed_min

    @property
    def v_max(self) -> float:
        return self.limits.speed_max

    @property
    def a_min(self) -> float:
        return self.limits.accel_min

    @property
    def a_max(self) -> float:
        return self.limits.accel_max

    @property
    def j_min(self) -> float:
        return self.limits.jerk_min

    @property
    def j_max(self) -> float:
        return self.limits.jerk_max

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], vehicle=None) -> "STPlannerConfig":
        """A config from a mapping of planner keys (unknown keys and bad values raise ConfigError naming the key),
        with the limits and f-hat of ``vehicle`` (a merge_world VehicleModel; default the paper's), which the mapping
        then may not set."""
        from merge_world.config import ConfigError, from_dict
        fixed = {} if vehicle is None else {"limits": vehicle.limits, "prediction": vehicle.prediction,
                                            "follower": vehicle.follower}
        if not isinstance(d, Mapping):
            raise ValueError(f"config must be a mapping, got {type(d).__name__}")
        shared = sorted(fixed.keys() & d.keys())
        if shared:
            raise ConfigError(f"st_planner: {', '.join(map(repr, shared))}: the shared vehicle model's "
                              "(merge_world.vehicle), not planner parameters")
        return from_dict(cls, {**d, **fixed}, "st_planner")
