"""What a merge imposes on the highway car that ends up behind the ego: the follower's reaction model.

A highway car that finds the ego in its lane ahead of it reacts as a Krauss driver (SUMO's default car-following
model; S. Krauss, 1998) does: every ``step`` s it drives at most the safe speed

    v_safe(g, v_l) = -b tau + sqrt((b tau)^2 + 2 b (g - min_gap + v_l^2 / (2 b_l)))

for a bumper gap g to a leader at speed v_l (b: its braking limit ``decel``, b_l: the deceleration it assumes the
leader can brake at, ``leader_decel``). It never speeds up while it reacts. The ego is assumed to hold its current
acceleration (>= 0) up to ``ego_speed_max``: what the plan does now, no braking in front of the follower. The
*imposed deceleration* is the strongest deceleration of that reaction over ``horizon`` s: it is what the follower
has to brake because of the merge, and it is what the ST planner's courtesy cost and Algorithm 1's courtesy check
(merge_supervisor) read. Krauss drivers brake late and hard, so a slow ego in the lane ahead of a faster car costs a
hard stop even when it is far ahead: this is what makes "creep into the junction" visible to the planner.

The follower exists once the ego's front is in the conflict area (``WorldSnapshot.conflict_start``: the junction's
entry, from where the highway drivers yield to the ego; the merge point when the world state does not say). It is
the nearest highway car whose front is behind the ego's front, at most ``range`` m back, and its gap is measured to
the ego's rear projected onto the highway (the route coordinate s is the distance to the merge point on both
lanes), which is what SUMO's junction model makes a car approaching the merge follow. A car beside the ego (its
front past the ego's rear: a negative gap) imposes an infinite deceleration: no reaction keeps the two apart. Before the
conflict area the ego is on the ramp and imposes nothing.

The reaction is simulated once per quantised (gap, follower speed, ego speed, ego acceleration) and remembered
(``FollowerReaction``); the quantisation rounds towards the harder case (gap down, follower speed up, ego speed and
acceleration down), so the value read is not below the exact one (up to a few per cent: the reaction's time step).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from .config import check

GAP_STEP = 0.5     # m, the quantisation of the reaction table
GAP_MAX = 60.0     # m: a follower further back is read as at this gap (the harder case)
SPEED_STEP = 0.5   # m/s
ACCEL_STEP = 0.5   # m/s^2
ACCEL_MAX = 4.5    # m/s^2: a harder ego acceleration is read as this
OVERLAP = math.inf  # the imposed deceleration of a follower that overlaps the ego: a collision, not a reaction


@dataclass(frozen=True)
class FollowerModel:
    """How the highway car behind the ego is assumed to react to it (defaults: the shipped traffic's drivers)."""
    tau: float = 0.4            # s, the driver's reaction time (Krauss tau)
    min_gap: float = 0.5        # m, the bumper gap it keeps at a standstill
    decel: float = 6.0          # m/s^2, its braking limit
    leader_decel: float = 6.0   # m/s^2, how hard it assumes the ego can brake
    step: float = 0.2           # s between its speed decisions (the simulation step)
    horizon: float = 10.0       # s of reaction simulated
    range: float = 100.0        # m behind the ego within which a car is its follower
    ego_speed_max: float = 30.0  # m/s, the ego's acceleration is assumed to end here

    def __post_init__(self) -> None:
        check(self.tau >= 0 and self.min_gap >= 0, "follower tau and min_gap must be >= 0")
        check(self.decel > 0 and self.leader_decel > 0, "follower decel and leader_decel must be > 0")
        check(0 < self.step <= self.horizon <= 60, "need 0 < follower step <= horizon <= 60 s")
        check(0 < self.range <= 1000 and self.ego_speed_max > 0, "follower range must be in (0, 1000] m")


@njit(cache=True)
def _safe_speed(gap, v_leader, tau, min_gap, b, b_leader):
    g = gap - min_gap + v_leader * v_leader / (2.0 * b_leader)
    if g <= 0.0:
        return 0.0
    return -b * tau + math.sqrt((b * tau) ** 2 + 2.0 * b * g)


@njit(cache=True)
def reaction_decel(gap, v_f, v_e, a_e, tau, min_gap, b, b_leader, step, n_steps, v_e_max):
    """The strongest deceleration (m/s^2) of a Krauss follower at bumper gap ``gap`` and speed ``v_f`` behind an
    ego at ``v_e`` accelerating at ``a_e`` (>= 0) up to ``v_e_max``. Above ``b`` when the follower cannot avoid
    coming closer than it may (it is then at its limit)."""
    worst = 0.0
    g, v, vl = gap, v_f, v_e
    for _ in range(n_steps):
        vn = min(v, _safe_speed(g, vl, tau, min_gap, b, b_leader))
        if vn < 0.0:
            vn = 0.0
        d = (v - vn) / step
        if d > worst:
            worst = d
        vn = max(vn, v - b * step)     # it cannot brake harder than its limit
        vl_next = min(vl + a_e * step, v_e_max)
        g += 0.5 * (vl + vl_next) * step - 0.5 * (v + vn) * step
        v, vl = vn, vl_next
        if vl >= v and _safe_speed(g, vl, tau, min_gap, b, b_leader) >= v:
            break                        # no longer closing and at a safe distance: the reaction is over
    return worst


@njit(cache=True)
def lookup(table, gap, v_f, v_e, a_e, p):
    """The imposed deceleration from the remembered reactions (filled on first use; nan = not yet simulated).
    ``p``: FollowerReaction.params (tau, min_gap, decel, leader_decel, step, n_steps, ego_speed_max)."""
    if gap < 0.0:
        return OVERLAP   # beside the ego in the conflict area: no reaction keeps them apart
    ng, nv, _, na = table.shape
    gi = min(int(math.floor(max(gap, 0.0) / GAP_STEP + 1e-9)), ng - 1)
    fi = min(int(math.ceil(max(v_f, 0.0) / SPEED_STEP - 1e-9)), nv - 1)
    ei = min(int(math.floor(max(v_e, 0.0) / SPEED_STEP + 1e-9)), nv - 1)
    ai = min(int(math.floor(max(a_e, 0.0) / ACCEL_STEP + 1e-9)), na - 1)
    if math.isnan(table[gi, fi, ei, ai]):
        table[gi, fi, ei, ai] = reaction_decel(gi * GAP_STEP, fi * SPEED_STEP, ei * SPEED_STEP, ai * ACCEL_STEP,
                                               p[0], p[1], p[2], p[3], p[4], int(p[5]), p[6])
    # the stored (float32) value, on the first use too: what a lookup returns must not depend on whether an
    # earlier lookup of the process filled the cell
    return table[gi, fi, ei, ai]


@njit(cache=True)
def follower_of(ego_s, ego_len, conflict_s, car_s, car_v, car_len, follower_range):
    """(bumper gap, speed, index) of the ego's follower, or (inf, 0, -1) when the ego is not in the conflict area or
    no car is within ``follower_range`` behind it. ``car_s``/``car_v``/``car_len``: fronts, speeds, lengths of the
    cars. A negative gap: the car overlaps the ego."""
    if ego_s <= conflict_s:
        return math.inf, 0.0, -1
    best = -1
    for m in range(car_s.shape[0]):
        if ego_s - follower_range <= car_s[m] < ego_s and (best < 0 or car_s[m] > car_s[best]):
            best = m
    if best < 0:
        return math.inf, 0.0, -1
    return ego_s - ego_len - car_s[best], car_v[best], best


class FollowerReaction:
    """The reaction model of one FollowerModel with its remembered reactions (one per process and model)."""

    def __init__(self, model: FollowerModel):
        self.model = model
        ng = int(round(min(model.range, GAP_MAX) / GAP_STEP)) + 1
        nv = int(round(model.ego_speed_max / SPEED_STEP)) + 1   # a faster follower is read as this fast
        na = int(round(ACCEL_MAX / ACCEL_STEP)) + 1
        self.table = np.full((ng, nv, nv, na), np.nan, dtype=np.float32)   # 18 MB for the defaults
        self.params = np.array([model.tau, model.min_gap, model.decel, model.leader_decel, model.step,
                                float(int(math.ceil(model.horizon / model.step - 1e-9))), model.ego_speed_max])

    def imposed_decel(self, ego_s: float, ego_len: float, ego_v: float, ego_a: float, conflict_s: float,
                      car_s: np.ndarray, car_v: np.ndarray, car_len: np.ndarray) -> float:
        """The deceleration the ego in this state imposes on its follower (0 when it has none)."""
        gap, v_f, _ = follower_of(ego_s, ego_len, conflict_s, car_s, car_v, car_len, self.model.range)
        if not math.isfinite(gap):
            return 0.0
        return float(lookup(self.table, gap, v_f, ego_v, ego_a, self.params))

    def of_snapshot(self, snap) -> float:
        """imposed_decel for a WorldSnapshot (its ego and the other cars as they are)."""
        s, v, _, length = snap.arrays()
        e = snap.ego
        return self.imposed_decel(e.s, e.length, e.speed, e.accel, snap.conflict_start, s, v, length)


@lru_cache(maxsize=4)
def follower_reaction(model: FollowerModel) -> FollowerReaction:
    """The process's FollowerReaction for ``model`` (its table is shared by every planner and check)."""
    return FollowerReaction(model)
