"""S-T speed planner: prediction -> lattice DP (exact fallback) -> OSQP smoothing -> validation -> fallbacks.

``STPlanner(config).plan(snapshot) -> Plan``.  The plan is on the simulator tick grid (0.2 s) from t = 0 (the
current state) to the horizon (5.0 s): t, s (absolute path coordinate), v, a, j, with j[0] = 0 (the jerk that led
to the current state is not planned) and ``jerk_command = j[1]``, the jerk to apply over the next tick.  The
trajectory is always the exact ``ego_step`` roll-out of its jerk sequence, so it is exactly what the simulator
bridge will do with those commands.

Courtesy (config courtesy, w_courtesy, w_courtesy_limit; lattice.py): the cars behind the ego (behind its rear now) are its
followers, which react to it: not obstacles while they stay behind its front, but what the plan imposes on them is
a cost. The paper's planner (courtesy off) treats every car
as an obstacle that does not react.

Sources, in order of preference:
  "dp+qp" / "exact_search+qp"  the QP smoothing of the lattice path (from the fast DP, or the exact search when
                               the DP found nothing) passes validation (limits, bumper gap >= 0 to every predicted
                               obstacle at every tick);
  "dp_only"                    the QP failed (status not solved, empty corridor, or its roll-out violates the
                               limits/corridor); the lattice path's jerk profile resampled to the tick grid passes
                               validation;
  "braking"                    no validated plan: feasible = False, a jerk-limited full stop (``brake_jerks``: ramp
                               a down at j_min to a_min, hold, release at j_max in time to reach v = 0 with a = 0).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from merge_world import prediction
from merge_world.courtesy import follower_reaction
from merge_world.jit_cache import drop_stale
from merge_world.prediction import ego_step_nb, predict_grid, sample_grid
from merge_world.world import WorldSnapshot, validate_snapshot  # noqa: F401 (validate_snapshot: re-exported)

from .config import STPlannerConfig
from .lattice import LatticeSpec, STLattice, START_COLLIDES, BUDGET
from .smoother import QPSmoother


@dataclass
class Plan:
    t: np.ndarray          # (N+1,) s from now, tick grid
    s: np.ndarray          # (N+1,) absolute path coordinate of the front bumper
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray          # j[0] = 0 (not planned), j[i] = jerk applied over (t[i-1], t[i]]
    feasible: bool
    reason: str
    cost: float            # lattice cost of the path the plan came from (inf when none)
    jerk_command: float    # = j[1]
    source: str            # "dp+qp", "exact_search+qp", "dp_only", "braking"
    timing: dict = field(default_factory=dict)   # ms: predict, dp, exact, qp, total
    min_gap: float = math.inf  # smallest predicted bumper gap along the plan (m)
    lattice_t: np.ndarray | None = None  # the lattice path the plan smooths (s from now), None when none was found
    lattice_s: np.ndarray | None = None  # its absolute path coordinate
    predicted: tuple | None = None  # (fronts (n_cars, N+1) at t, lengths, PredictionParams): f-hat's cars planned around


@njit(cache=True)
def rollout(v0, a0, jerks, dt, lim):
    """Exact ego_step roll-out from s = 0: arrays (N+1,) s, v, a, applied j (j[0] = 0)."""
    N = jerks.shape[0]
    s = np.zeros(N + 1)
    v = np.zeros(N + 1)
    a = np.zeros(N + 1)
    j = np.zeros(N + 1)
    v[0] = v0
    a[0] = a0
    for i in range(N):
        s[i + 1], v[i + 1], a[i + 1], j[i + 1] = ego_step_nb(s[i], v[i], a[i], jerks[i], dt, lim[0], lim[1],
                                                             lim[2], lim[3], lim[4], lim[5])
    return s, v, a, j


@njit(cache=True)
def traj_min_gap(s_abs, ego_len, S, L, merge_s, followers_yield=False):
    """Smallest route_gap between the ego trajectory s_abs (T,) and the cars S (M, T) (inf if none on route); with
    ``followers_yield`` not to a car behind the ego's rear at t = 0 while its front is behind the ego's (the
    lattice's rule with courtesy on)."""
    best = np.inf
    for t in range(s_abs.shape[0]):
        es = s_abs[t]
        er = es - ego_len
        for m in range(S.shape[0]):
            cs = S[m, t]
            if cs <= merge_s or (followers_yield and cs < es and S[m, 0] <= s_abs[0] - ego_len):
                continue
            cr = max(cs - L[m], merge_s)
            if cr >= es:
                g = cr - es
            elif cs <= er:
                g = er - cs
            else:
                g = -min(cs - er, es - cr)
            if g < best:
                best = g
    return best


@njit(cache=True)
def limits_ok(v, a, j, lim, tol):
    for i in range(v.shape[0]):
        if v[i] < lim[0] - tol or v[i] > lim[1] + tol:
            return False
    for i in range(1, v.shape[0]):
        if a[i] < lim[2] - tol or a[i] > lim[3] + tol or j[i] < lim[4] - tol or j[i] > lim[5] + tol:
            return False
    return True


@njit(cache=True)
def corridor(s_dp_lat, ego_len, Flat, Rlat, Onlat, Ftick, Rtick, Ontick, margin, followers_yield=False):
    """QP corridor (ticks 1..N) from the sides of the obstacles the lattice path passes.

    An obstacle is 'below' the path (the ego is ahead of it) if at its first on-route lattice node the ego's rear
    is at or beyond its front; otherwise it is 'above'.  Below -> lower bound front + L_e + margin, above ->
    upper bound rear - margin, at every tick where the obstacle is on the route.  Inputs are relative to ego s.
    With ``followers_yield`` a car below that was behind the ego's rear at layer 0 is the ego's follower and bounds
    nothing (the lattice's rule).
    """
    M = Flat.shape[0]
    T = Ftick.shape[1]
    lower = np.full(T - 1, -1e6)
    upper = np.full(T - 1, 1e6)
    for m in range(M):
        side = 0
        for k in range(Flat.shape[1]):
            if Onlat[m, k]:
                side = 1 if s_dp_lat[k] - ego_len >= Flat[m, k] else -1
                break
        if side == 0 or (side == 1 and followers_yield and Flat[m, 0] <= -ego_len):
            continue
        for t in range(1, T):
            if not Ontick[m, t]:
                continue
            if side == 1:
                lo = Ftick[m, t] + ego_len + margin
                if lo > lower[t - 1]:
                    lower[t - 1] = lo
            else:
                up = Rtick[m, t] - margin
                if up < upper[t - 1]:
                    upper[t - 1] = up
    return lower, upper


@njit(cache=True)
def _stop_viable(v, a, dt, lim):
    """True if ramping a up at j_max (the last step only up to 0) from (v, a) keeps v >= 0 until a >= 0."""
    jmax = lim[5]
    if v < -1e-12:
        return False
    while a < 0.0:
        a = min(a + jmax * dt, 0.0)
        v = v + a * dt
        if v < -1e-12:
            return False
    return True


@njit(cache=True)
def brake_jerks(v0, a0, N, dt, lim):
    """Jerk-limited braking to a stop on the tick grid.

    Each tick takes the most negative jerk (down to j_min, never taking a below a_min) after which a release (a ramped
    back up to 0 at j_max) still keeps v >= 0: i.e. ramp a down at j_min to a_min, hold, and release in time to
    reach v = 0 with a = 0.  Found by bisection; viability is monotone in the jerk.  If no jerk is viable (the
    state admits no jerk-limited stop) it releases at j_max.
    """
    vmin, vmax, amin, amax, jmin, jmax = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    out = np.zeros(N)
    v = v0
    a = a0
    for i in range(N):
        lo = max(jmin, (amin - a) / dt)   # most braking jerk allowed
        hi = min(jmax, (amax - a) / dt)
        if hi < lo:
            hi = lo
        a_lo = a + lo * dt
        if _stop_viable(v + a_lo * dt, a_lo, dt, lim):
            j = lo
        else:
            a_hi = a + hi * dt
            if not _stop_viable(v + a_hi * dt, a_hi, dt, lim):
                j = hi
            else:
                jl = lo
                jh = hi
                for _ in range(60):
                    jm = 0.5 * (jl + jh)
                    am = a + jm * dt
                    if _stop_viable(v + am * dt, am, dt, lim):
                        jh = jm
                    else:
                        jl = jm
                j = jh
        out[i] = j
        a1 = min(max(a + j * dt, amin), amax)
        v1 = min(max(v + a1 * dt, vmin), vmax)
        a = (v1 - v) / dt
        v = v1
    return out


# the kernels that call merge_world.prediction: recompiled when it changes (merge_world.jit_cache)
drop_stale([rollout], prediction)


# ----------------------------------------------------------------------------------------------- planner
class STPlanner:
    def __init__(self, config: STPlannerConfig | None = None):
        self.cfg = cfg = config or STPlannerConfig()
        self.spec = LatticeSpec.from_config(cfg)
        self.lattice = STLattice(self.spec, follower_reaction(cfg.follower) if self.spec.courtesy else None)
        self.qp = QPSmoother(cfg)
        self.lim = np.array([cfg.v_min, cfg.v_max, cfg.a_min, cfg.a_max, cfg.j_min, cfg.j_max])
        self.t_lat = np.arange(cfg.n_layers) * cfg.lattice_dt
        self.t_tick = np.arange(cfg.n_ticks + 1) * cfg.tick_dt
        self.n_pred = int(math.ceil(max(self.t_lat[-1], self.t_tick[-1]) / cfg.prediction.dt - 1e-9))
        self.stats = {"plans": 0, "exact_search": 0, "dp_only": 0, "braking": 0}
        if cfg.warmup:
            self._warmup()

    # -- helpers
    def _predict(self, snapshot: WorldSnapshot):
        s0, v0, _, L = snapshot.arrays()
        cfg = self.cfg
        pred = cfg.prediction
        S, V = predict_grid(s0, v0, L, self.n_pred, pred.dt, pred.headway, pred.standstill, pred.max_decel)
        Slat, Vlat = sample_grid(S, V, pred.dt, self.t_lat)
        Stick, _ = sample_grid(S, V, pred.dt, self.t_tick)
        return Slat, Vlat, Stick, L

    def _resample_jerk(self, s_lat: np.ndarray, v0: float, a0: float) -> np.ndarray:
        """The lattice path's (piecewise-constant) jerk at the midpoint of every tick."""
        dt = self.cfg.lattice_dt
        v = np.diff(s_lat) / dt
        a = np.diff(np.concatenate(([v0], v))) / dt
        j = np.diff(np.concatenate(([a0], a))) / dt
        mid = self.t_tick[1:] - 0.5 * self.cfg.tick_dt
        k = np.minimum((mid / dt).astype(np.int64), j.size - 1)
        return j[k]

    def _hold_before_conflict(self, s_lat: np.ndarray, conflict_rel: float, upper: np.ndarray) -> None:
        """While the lattice path waits before the conflict area, so does the QP (upper bound, in place): the smoothed
        path must not creep into the junction where the lattice chose to wait. Up to the last layer before the path
        enters it; nothing when it starts inside."""
        if conflict_rel < 0.0:
            return
        past = np.nonzero(s_lat > conflict_rel)[0]
        t_wait = self.t_lat[past[0] - 1] if past.size else self.t_lat[-1]
        ticks = self.t_tick[1:] <= t_wait + 1e-9
        upper[ticks] = np.minimum(upper[ticks], conflict_rel)

    def _brake(self, v0: float, a0: float):
        cfg = self.cfg
        jer = brake_jerks(v0, a0, cfg.n_ticks, cfg.tick_dt, self.lim)
        s, v, a, j = rollout(v0, a0, jer, cfg.tick_dt, self.lim)
        if limits_ok(v, a, j, self.lim, cfg.validation_tol):
            return s, v, a, j, "jerk-limited stop"
        return s, v, a, j, "no jerk-limited stop exists from the current state: the limits are exceeded"

    def _warmup(self) -> None:
        from merge_world.scenes import make_snapshot
        dt = self.cfg.tick_dt
        snap = make_snapshot(ego_s=100.0, ego_v=15.0, ego_a=0.0, cars=[(150.0, 12.0), (170.0, 12.0)], dt=dt)
        self.plan(snap)
        self.plan(make_snapshot(ego_s=158.0, ego_v=20.0, cars=[(163.0, 0.0), (150.0, 10.0)], dt=dt))
        Slat, _, _, L = self._predict(snap)
        self.lattice.solve(15.0, 0.0, 5.0, Slat - 100.0, np.maximum(Slat - L[:, None], 161.5) - 100.0,
                           Slat > 161.5, force_exact=True)
        self._brake(0.5, -6.0)
        self.stats = {k: 0 for k in self.stats}

    # -- main entry
    def plan(self, snapshot: WorldSnapshot) -> Plan:
        t0 = time.perf_counter()
        validate_snapshot(snapshot)
        cfg = self.cfg
        if abs(snapshot.dt - cfg.tick_dt) > 1e-9:
            # the plan's grid, its first jerk's duration and Algorithm 1's sample-by-sample comparison with the
            # policy's rollout (on the world state's dt) all assume one tick
            raise ValueError(f"world state: field 'dt' ({snapshot.dt!r} s) differs from the planner's tick_dt "
                             f"({cfg.tick_dt!r} s)")
        ego = snapshot.ego
        s0, v0, a0, Le = float(ego.s), float(ego.speed), float(ego.accel), float(ego.length)
        merge = float(snapshot.merge_s)
        Slat, Vlat, Stick, L = self._predict(snapshot)
        yields = self.spec.courtesy   # the cars behind the ego are followers that react, not obstacles
        Flat = Slat - s0
        Rlat = np.maximum(Slat - L[:, None], merge) - s0
        Onlat = Slat > merge
        t1 = time.perf_counter()
        res = self.lattice.solve(v0, a0, Le, Flat, Rlat, Onlat, exact_fallback=cfg.exact_fallback,
                                 max_expansions=cfg.exact_max_expansions,
                                 cars=(Flat, Vlat, L, snapshot.conflict_start - s0))
        t2 = time.perf_counter()
        timing = {"predict": (t1 - t0) * 1e3, "dp": res.dp_ms, "exact": res.exact_ms}
        self.stats["plans"] += 1
        if res.source == "exact_search":
            self.stats["exact_search"] += 1
        out = None
        reason = ""
        if res.found:
            s_ref = np.interp(self.t_tick[1:], self.t_lat, res.s)
            Ftick = Stick - s0
            Rtick = np.maximum(Stick - L[:, None], merge) - s0
            lower, upper = corridor(res.s, Le, Flat, Rlat, Onlat, Ftick, Rtick, Stick > merge,
                                    cfg.qp_corridor_margin, yields)
            if cfg.courtesy and cfg.hold_before_conflict:
                self._hold_before_conflict(res.s, snapshot.conflict_start - s0, upper)
            qr = self.qp.solve(v0, a0, s_ref, lower, upper)
            prefix = "dp" if res.source == "dp" else "exact_search"
            if qr.ok:
                s, v, a, j = rollout(v0, a0, qr.jerk, cfg.tick_dt, self.lim)
                gap = traj_min_gap(s + s0, Le, Stick, L, merge, yields)
                if gap >= 0.0 and limits_ok(v, a, j, self.lim, cfg.validation_tol):
                    out = (s, v, a, j, prefix + "+qp", gap, "ok")
                else:
                    reason = f"QP solution fails validation (min gap {gap:.3f} m)"
            else:
                reason = f"QP not solved ({qr.status})"
            if out is None:
                s, v, a, j = rollout(v0, a0, self._resample_jerk(res.s, v0, a0), cfg.tick_dt, self.lim)
                gap = traj_min_gap(s + s0, Le, Stick, L, merge, yields)
                if gap >= 0.0 and limits_ok(v, a, j, self.lim, cfg.validation_tol):
                    out = (s, v, a, j, "dp_only", gap, reason + "; using the resampled lattice path")
                    self.stats["dp_only"] += 1
                else:
                    reason += f"; resampled lattice path fails validation (min gap {gap:.3f} m)"
        else:
            if res.status == START_COLLIDES:
                reason = "the ego already overlaps a predicted obstacle"
            elif res.status == BUDGET:
                reason = "exact search exceeded its expansion budget"
            else:
                reason = "no collision-free path on the S-T lattice"
        t3 = time.perf_counter()
        timing["qp"] = (t3 - t2) * 1e3
        if out is not None:
            s, v, a, j, source, gap, why = out
            feasible = True
        else:
            s, v, a, j, how = self._brake(v0, a0)
            gap = traj_min_gap(s + s0, Le, Stick, L, merge, yields)
            source, feasible, why = "braking", False, f"{reason}; braking: {how}"
            self.stats["braking"] += 1
        timing["total"] = (time.perf_counter() - t0) * 1e3
        return Plan(t=self.t_tick.copy(), s=s + s0, v=v, a=a, j=j, feasible=feasible, reason=why,
                    cost=float(res.cost), jerk_command=float(j[1]), source=source, timing=timing,
                    min_gap=float(gap), lattice_t=self.t_lat.copy() if res.found else None,
                    lattice_s=res.s + s0 if res.found else None, predicted=(Stick, L, cfg.prediction))


def profile_min_gap(snapshot: WorldSnapshot, plan_or_s, times=None, config: STPlannerConfig | None = None) -> float:
    """Smallest predicted route gap (m) between a planned ego trajectory and the other cars.

    ``plan_or_s`` is a Plan (its t and s are used) or an array of absolute ego s at ``times`` (s from now).
    The cars are predicted with f-hat (``prediction.predict_obstacles``).  inf when no car is on the route.
    """
    from merge_world.prediction import predict_obstacles
    if isinstance(plan_or_s, Plan):
        times, s_abs = plan_or_s.t, plan_or_s.s
    else:
        s_abs = plan_or_s
        if times is None:
            raise ValueError("times are required when passing an s array")
    s_abs = np.asarray(s_abs, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    if s_abs.shape != times.shape:
        raise ValueError(f"s has shape {s_abs.shape} but times has shape {times.shape}")
    S, _, L = predict_obstacles(snapshot, times, (config or STPlannerConfig(warmup=False)).prediction)
    return float(traj_min_gap(s_abs, float(snapshot.ego.length), S, L, float(snapshot.merge_s)))
