"""Dynamic programming over the S-T lattice (numba), with an exact feasibility fallback.

Lattice
    Layer k is the time t_k = k * dt (dt = 0.3 s, k = 0 .. 17), cell i the position s_i = i * ds (ds = 0.05 m,
    i = 0 .. n_cells - 1, s = 0 at the ego's current front bumper).  A path is one cell per layer, cell 0 at layer 0.
    v, a, j are the backward finite differences of the lattice points; the current speed v0 and acceleration a0
    define the virtual previous points, so v_1 = s_1 / dt, a_1 = (v_1 - v0) / dt, j_1 = (a_1 - a0) / dt,
    j_2 = (a_2 - a_1) / dt and so on.  The limits on v, a and j are checked on every transition.
    With ds = 0.05, dt = 0.3: v = d1 * ds/dt, a = d2 * ds/dt^2, j = d3 * ds/dt^3 for integers d1 in 0..180,
    d2 in [-10, 8], d3 in [-2, 2] (from layer 2 on for a, from layer 3 on for j; earlier ones involve v0, a0).

Obstacles
    A car with predicted front s_o(t) occupies [max(s_o - L, merge_s), s_o] on the ego's route, and only when
    s_o > merge_s.  The ego (front s_e, length L_e) occupies [s_e - L_e, s_e].  A node whose interval overlaps an
    obstacle's is infeasible (hard constraint).  d_min is the smallest bumper gap (``merge_world.world.route_gap``).

Cost of a step into node (k, i), multiplied by dt so that the sum approximates the paper's integral:
    dt * ( [w1 if d_min < d_c else w2 / d_min] (0 when no obstacle is on the route)
           + w3 (v - v*)^2 + w4 a^2 + w5 j^2 )

Courtesy (an extension of the paper; off, the paper's planner, unless the config's ``courtesy`` is on)
    A node whose ego front is in the conflict area has a follower (``merge_world.courtesy.follower_of``: the
    nearest predicted car behind the ego's front; ``_imposed`` says how its state is read). The step into it adds
        dt * ( w_courtesy * max(0, min(b, limit_decel) - comfortable_decel)^2 + [w_courtesy_limit if b > limit_decel] )
    (a car beside the ego in the conflict area: b beyond any limit).
    where b is the deceleration that the ego, at the step's v and a, imposes on that follower
    (``merge_world.courtesy``: a Krauss driver's reaction). So the cheapest path waits before the merge point
    rather than entering the lane slower than the follower can accept, and cuts in only where the gap allows it.

Fast DP (``_dp_kernel``)
    Per node (layer k, cell i) it keeps only the best cost of any incoming path, the parent cell of that path and
    the velocity and acceleration at the node along it (Apollo-style).  The jerk (and acceleration) limits of the
    outgoing transitions are checked against that single history.  This keeps the DP at O(nodes * 5) transitions
    (about 0.3 ms) but makes it approximate: a node reached by a cheaper path with an unsuitable (v, a) hides a
    costlier path whose (v, a) would have allowed a collision-free continuation.  So it can miss the optimum and,
    worse, report "no path" when one exists.

Pruning by a bound (``STLattice.solve``; the same path, cost and status as the DP without it, bit for bit)
    Every step cost is >= 0 (the weights are), so a node's cost only grows along a path. A first, cheap pass of the
    same DP expands only the cheapest node of each of ``guide_buckets`` equal cell ranges of a layer; the cost U of
    the path it finds is an upper bound. The full DP then skips expanding any node whose cost exceeds U. Every node
    whose cost is <= U keeps exactly the cost, (v, a) and parent it has without the bound: its winning parent cost
    no more than it, so it was expanded; a parent that was skipped, or whose own history changed because of a skip,
    costs more than U and offers more than U, so it wins nothing and ties with nothing. When the pruned DP's best
    path costs <= U it is therefore the unpruned DP's answer (ties fall to the lowest cell in both); otherwise
    (the single-history DP can miss the guide's path) the DP runs again without the bound. The node costs (the
    gap tests) are computed once per call and shared by the passes.

Exact feasibility search (``_exact_kernel``)
    Run only when the fast DP finds no collision-free path to the last layer.  Depth-first search over the full
    state (layer, cell, incoming velocity cells d1, incoming acceleration cells d2), the smoothest continuation
    (smallest |jerk|) first, with a visited bitset over the full state space so that every state is expanded at
    most once.  The successors of a state depend only on that state, so it returns a feasible path if and only if
    one exists on the lattice (it is not optimal; its cost is reported).  The bitset is allocated once (23 MB for
    the paper's lattice) and only the bits set are cleared after each search.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from merge_world import courtesy
from merge_world.courtesy import OVERLAP, follower_of, lookup
from merge_world.jit_cache import drop_stale

INF = np.inf
TOL = 1e-9

# status codes
FOUND = 0
NO_PATH = -1
START_COLLIDES = -2
BUDGET = -3

GUIDE_BUCKETS = 32   # the guide pass's cell ranges per layer (the bound's quality against its cost; validation seeds)


@dataclass(frozen=True)
class LatticeSpec:
    dt: float = 0.3
    ds: float = 0.05
    n_layers: int = 18
    n_cells: int = 3001
    v_min: float = 0.0
    v_max: float = 30.0
    a_min: float = -6.0
    a_max: float = 4.5
    j_min: float = -5.0
    j_max: float = 5.0
    w1: float = 1e7
    w2: float = 10.0
    w3: float = 0.5
    w4: float = 10.0
    w5: float = 10.0
    v_star: float = 30.0
    d_c: float = 5.0
    w_courtesy: float = 0.0
    comfortable_decel: float = 3.0
    w_courtesy_limit: float = 0.0
    limit_decel: float = 6.0

    @classmethod
    def from_config(cls, cfg) -> "LatticeSpec":
        on = cfg.courtesy
        return cls(cfg.lattice_dt, cfg.ds, cfg.n_layers, cfg.n_cells, cfg.v_min, cfg.v_max, cfg.a_min, cfg.a_max,
                   cfg.j_min, cfg.j_max, cfg.w1, cfg.w2, cfg.w3, cfg.w4, cfg.w5, cfg.v_star, cfg.d_c,
                   cfg.w_courtesy if on else 0.0, cfg.courtesy_comfortable_decel,
                   cfg.w_courtesy_limit if on else 0.0, cfg.courtesy_limit_decel)

    @property
    def courtesy(self) -> bool:
        return self.w_courtesy > 0 or self.w_courtesy_limit > 0

    @property
    def n_v(self) -> int:
        return int(math.floor(self.v_max * self.dt / self.ds + 1e-6)) + 1

    @property
    def d2_min(self) -> int:
        return int(math.ceil(self.a_min * self.dt ** 2 / self.ds - 1e-6))

    @property
    def d2_max(self) -> int:
        return int(math.floor(self.a_max * self.dt ** 2 / self.ds + 1e-6))

    @property
    def n_a(self) -> int:
        return self.d2_max - self.d2_min + 1

    def arrays(self):
        lim = np.array([self.v_min, self.v_max, self.a_min, self.a_max, self.j_min, self.j_max], dtype=np.float64)
        w = np.array([self.w1, self.w2, self.w3, self.w4, self.w5, self.v_star, self.d_c, self.w_courtesy,
                      self.comfortable_decel, self.w_courtesy_limit, self.limit_decel], dtype=np.float64)
        return lim, w


@dataclass
class LatticeResult:
    found: bool
    source: str                 # "dp", "exact_search", or "none"
    status: int
    cells: np.ndarray | None    # (n_layers,) int cell per layer
    s: np.ndarray | None        # (n_layers,) relative s (m)
    cost: float
    dp_ms: float
    exact_ms: float
    exact_expansions: int = 0
    dp_passes: int = 0          # 1: the DP alone; 2: the guide and the DP (bounded when dp_bound < inf); 3: and
    dp_bound: float = INF       # the DP again unbounded, its bounded best above dp_bound (module docstring)


@njit(cache=True)
def _compact(front, rear, on, follows):
    """Per layer, the (front, rear) of the obstacles on the route and whether each is a follower that yields
    (``follows``, per obstacle): arrays (K, M) plus counts (K,)."""
    M = front.shape[0]
    K = front.shape[1]
    fr = np.empty((K, max(M, 1)))
    rr = np.empty((K, max(M, 1)))
    yf = np.zeros((K, max(M, 1)), dtype=np.bool_)
    cnt = np.zeros(K, dtype=np.int64)
    for k in range(K):
        c = 0
        for m in range(M):
            if on[m, k]:
                fr[k, c] = front[m, k]
                rr[k, c] = rear[m, k]
                yf[k, c] = follows[m]
                c += 1
        cnt[k] = c
    return fr, rr, yf, cnt


@njit(cache=True, inline="always")
def _min_gap(s, ego_len, fr, rr, yf, cnt, k):
    """Smallest bumper gap from an ego with front s to the obstacles of layer k (inf: none; < 0: overlap). An
    obstacle that yields (``yf``: with the courtesy cost on, a car behind the ego's rear at layer 0) is not one
    while its front is behind the ego's: it reacts to the ego, and what that costs it is the courtesy term."""
    best = INF
    rear_e = s - ego_len
    for m in range(cnt[k]):
        f = fr[k, m]
        r = rr[k, m]
        if yf[k, m] and f < s:
            continue
        if r >= s:
            g = r - s
        elif f <= rear_e:
            g = rear_e - f
        else:
            g = -min(f - rear_e, s - r)
        if g < best:
            best = g
    return best


@njit(cache=True, inline="always")
def _node_cost(g, w1, w2, dc):
    if g < 0.0:
        return INF
    if g == INF:
        return 0.0
    if g < dc:
        return w1
    return w2 / g


@njit(cache=True, inline="always")
def _get_node_cost(k, i, ds, ego_len, fr, rr, yf, cnt, w1, w2, dc, ncost, nstamp, call_id):
    if nstamp[k, i] != call_id:
        ncost[k, i] = _node_cost(_min_gap(i * ds, ego_len, fr, rr, yf, cnt, k), w1, w2, dc)
        nstamp[k, i] = call_id
    return ncost[k, i]


@njit(cache=True, inline="always")
def _courtesy_cost(b, w):
    """The courtesy term of a step (without dt) for an imposed deceleration b, read up to the limit: beyond it the
    follower brakes at its limit whatever b says, and a bounded cost lets the ego still merge where every gap asks
    that much (dense traffic) instead of waiting for ever. Beyond the limit (the follower cannot keep its gap: a
    collision unless it is luckier than its model) w_courtesy_limit is added, as w1 is inside d_c."""
    over = min(b, w[10]) - w[8]
    c = w[7] * over * over if over > 0.0 else 0.0
    if b > w[10]:
        c += w[9]
    return c


@njit(cache=True, inline="always")
def _imposed(s, v, a, k, dt, ego_len, fol, table, fparams):
    """The deceleration an ego with front s, speed v and acceleration a at layer k imposes on its follower (0: none;
    OVERLAP: a car beside it). ``fol``: (car fronts (M, K), car speeds (M, K), car lengths (M,), [conflict area's start,
    follower range]) relative to the ego's s.

    f-hat does not make the follower react to the ego, so once the ego has cut in, the follower's predicted front
    runs into it. The follower's reaction is therefore read from where it was when the ego entered the conflict area
    (the entry layer estimated from this node's speed and acceleration; layer 0 when the ego is inside already),
    with the ego's speed then. An overlap at layer k counts only with a car that was beside or ahead of the ego at
    layer 0: the ego passes a car in the conflict area, which then brakes at its limit (OVERLAP; the collision itself
    is the obstacle test's, where the car is on the route)."""
    conflict = fol[3][0]
    g, vf, m = follower_of(s, ego_len, conflict, fol[0][:, k], fol[1][:, k], fol[2], fol[3][1])
    if g == INF:
        return 0.0
    if g < 0.0 and fol[0][m, 0] > -ego_len:
        return OVERLAP
    # s since the ego entered: back along this node's speed and acceleration, (s - conflict) = v T - a T^2 / 2
    d = s - conflict
    if a > 1e-6 and v * v >= 2.0 * a * d:
        inside = (v - math.sqrt(v * v - 2.0 * a * d)) / a
    else:
        inside = d / max(v, 0.1)
    j = min(int(math.floor(max(k * dt - inside, 0.0) / dt + 0.5)), k)
    s_in = max(conflict, 0.0) if j == 0 else conflict
    v_in = max(v - max(a, 0.0) * (k - j) * dt, 0.0)
    g, vf, m = follower_of(s_in, ego_len, s_in - 1.0, fol[0][:, j], fol[1][:, j], fol[2], fol[3][1])
    if g == INF:
        return 0.0
    if g < 0.0:
        return OVERLAP                                # it entered beside a car
    return lookup(table, g, vf, v_in, a, fparams)


@njit(cache=True)
def _dp_kernel(v0, a0, ego_len, fr, rr, yf, cnt, K, n_s, ds, dt, lim, w,
               cost, vel, acc, par, stamp, ncost, nstamp, call_id, path_out,
               courteous, fol, table, fparams, node_id, buckets, bound, pick):
    """Fast DP.  Returns (status, best cost).  path_out receives the cells when status == FOUND.

    ``call_id`` stamps this pass's nodes, ``node_id`` the node costs (shared by the passes of one solve).
    ``buckets`` > 0: the guide pass, expanding only the cheapest node of each of that many equal cell ranges of a
    layer (``pick``: work array of at least ``buckets``); 0: every node. ``bound``: nodes costing more are not
    expanded (inf: none skipped)."""
    vmin, vmax, amin, amax, jmin, jmax = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    w1, w2, w3, w4, w5, vstar, dc = w[0], w[1], w[2], w[3], w[4], w[5], w[6]
    kv = ds / dt
    inv_dt = 1.0 / dt
    if _get_node_cost(0, 0, ds, ego_len, fr, rr, yf, cnt, w1, w2, dc, ncost, nstamp, node_id) == INF:
        return START_COLLIDES, INF
    cost[0, 0] = 0.0
    vel[0, 0] = v0
    acc[0, 0] = a0
    par[0, 0] = -1
    stamp[0, 0] = call_id
    lo = 0
    hi = 0
    for k in range(K - 1):
        nlo = n_s
        nhi = -1
        n_pick = 0
        if buckets > 0:     # the guide pass: the cheapest node of each bucket, in cell order
            width = (hi - lo) // buckets + 1
            for b in range(buckets):
                pick[b] = -1
            for i in range(lo, hi + 1):
                if stamp[k, i] == call_id:
                    b = (i - lo) // width
                    if pick[b] < 0 or cost[k, i] < cost[k, pick[b]]:
                        pick[b] = i
            n_pick = buckets
        for q in range(lo, hi + 1) if buckets == 0 else range(n_pick):
            i = q if buckets == 0 else pick[q]
            if i < 0 or stamp[k, i] != call_id:
                continue
            c = cost[k, i]
            if c > bound:
                continue
            v = vel[k, i]
            a = acc[k, i]
            alo = max(amin, a + jmin * dt)
            ahi = min(amax, a + jmax * dt)
            vlo = max(vmin, v + alo * dt)
            vhi = min(vmax, v + ahi * dt)
            if vlo > vhi + TOL:
                continue
            ilo = i + int(math.ceil(vlo * dt / ds - 1e-7))
            ihi = i + int(math.floor(vhi * dt / ds + 1e-7))
            if ilo < i:
                ilo = i
            if ihi > n_s - 1:
                ihi = n_s - 1
            for i2 in range(ilo, ihi + 1):
                v2 = (i2 - i) * kv
                a2 = (v2 - v) * inv_dt
                j2 = (a2 - a) * inv_dt
                if (v2 < vmin - TOL or v2 > vmax + TOL or a2 < amin - TOL or a2 > amax + TOL
                        or j2 < jmin - TOL or j2 > jmax + TOL):
                    continue
                # (inlined by hand: a call passing the work arrays costs ~40 ns per transition)
                if nstamp[k + 1, i2] != node_id:
                    nc = _node_cost(_min_gap(i2 * ds, ego_len, fr, rr, yf, cnt, k + 1), w1, w2, dc)
                    ncost[k + 1, i2] = nc
                    nstamp[k + 1, i2] = node_id
                else:
                    nc = ncost[k + 1, i2]
                if nc == INF:
                    continue
                dv = v2 - vstar
                c2 = c + dt * (nc + w3 * dv * dv + w4 * a2 * a2 + w5 * j2 * j2)
                if courteous and i2 * ds > fol[3][0]:
                    c2 += dt * _courtesy_cost(_imposed(i2 * ds, v2, a2, k + 1, dt, ego_len, fol, table, fparams), w)
                if stamp[k + 1, i2] != call_id or c2 < cost[k + 1, i2]:
                    stamp[k + 1, i2] = call_id
                    cost[k + 1, i2] = c2
                    vel[k + 1, i2] = v2
                    acc[k + 1, i2] = a2
                    par[k + 1, i2] = i
                    if i2 < nlo:
                        nlo = i2
                    if i2 > nhi:
                        nhi = i2
        if nhi < 0:
            return NO_PATH, INF
        lo = nlo
        hi = nhi
    best = INF
    bi = -1
    for i in range(lo, hi + 1):
        if stamp[K - 1, i] == call_id and cost[K - 1, i] < best:
            best = cost[K - 1, i]
            bi = i
    if bi < 0:
        return NO_PATH, INF
    i = bi
    for k in range(K - 1, -1, -1):
        path_out[k] = i
        i = par[k, i]
    return FOUND, best


@njit(cache=True)
def _exact_kernel(v0, a0, ego_len, fr, rr, yf, cnt, K, n_s, ds, dt, lim, n_v, d2min, n_a,
                  bits, vlist, ncost, nstamp, call_id, w, path_out, max_expansions):
    """Exact DFS over (layer, cell, d1, d2).  Returns (status, expansions).  Clears the bits it set."""
    vmin, vmax, amin, amax, jmin, jmax = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    w1, w2, dc = w[0], w[1], w[6]
    kv = ds / dt
    inv_dt = 1.0 / dt
    if _get_node_cost(0, 0, ds, ego_len, fr, rr, yf, cnt, w1, w2, dc, ncost, nstamp, call_id) == INF:
        return START_COLLIDES, 0
    si = np.zeros(K, dtype=np.int64)
    sd1 = np.zeros(K, dtype=np.int64)
    sv = np.zeros(K)
    sa = np.zeros(K)
    sc = np.zeros(K, dtype=np.int64)      # next choice index
    sctr = np.zeros(K, dtype=np.int64)    # centre cell (zero jerk)
    slo = np.zeros(K, dtype=np.int64)
    shi = np.zeros(K, dtype=np.int64)
    nvis = 0
    cap = vlist.shape[0]
    overflow = False
    expansions = 0
    status = NO_PATH
    depth = 0
    si[0] = 0
    sv[0] = v0
    sa[0] = a0
    # children range of the root
    d = 0
    while True:
        if sc[d] == 0:
            # first visit: compute the successor range
            i = si[d]
            v = sv[d]
            a = sa[d]
            alo = max(amin, a + jmin * dt)
            ahi = min(amax, a + jmax * dt)
            vlo = max(vmin, v + alo * dt)
            vhi = min(vmax, v + ahi * dt)
            lo_ = i + int(math.ceil(vlo * dt / ds - 1e-7))
            hi_ = i + int(math.floor(vhi * dt / ds + 1e-7))
            if lo_ < i:
                lo_ = i
            if hi_ > n_s - 1:
                hi_ = n_s - 1
            slo[d] = lo_
            shi[d] = hi_
            ctr = i + int(math.floor((v + a * dt) * dt / ds + 0.5))
            sctr[d] = ctr
            expansions += 1
            if expansions > max_expansions:
                status = BUDGET
                break
        # next candidate
        pushed = False
        while True:
            c = sc[d]
            m = (c + 1) // 2
            off = -m if (c % 2 == 1) else m
            sc[d] = c + 1
            ctr = sctr[d]
            if ctr - m < slo[d] and ctr + m > shi[d] and m > 0:
                break  # both sides exhausted
            i2 = ctr + off
            if i2 < slo[d] or i2 > shi[d]:
                continue
            i = si[d]
            v = sv[d]
            a = sa[d]
            v2 = (i2 - i) * kv
            a2 = (v2 - v) * inv_dt
            j2 = (a2 - a) * inv_dt
            if (v2 < vmin - TOL or v2 > vmax + TOL or a2 < amin - TOL or a2 > amax + TOL
                    or j2 < jmin - TOL or j2 > jmax + TOL):
                continue
            k2 = d + 1
            if nstamp[k2, i2] != call_id:
                nc = _node_cost(_min_gap(i2 * ds, ego_len, fr, rr, yf, cnt, k2), w1, w2, dc)
                ncost[k2, i2] = nc
                nstamp[k2, i2] = call_id
            else:
                nc = ncost[k2, i2]
            if nc == INF:
                continue
            d1 = i2 - i
            if k2 >= 2:
                d2i = d1 - sd1[d] - d2min
                if d2i < 0 or d2i >= n_a:
                    continue
            else:
                d2i = 0
            if d1 >= n_v:
                continue
            key = ((k2 * n_s + i2) * n_v + d1) * n_a + d2i
            word = key >> 6
            bit = np.uint64(1) << np.uint64(key & 63)
            if bits[word] & bit:
                continue
            bits[word] |= bit
            if nvis < cap:
                vlist[nvis] = word
                nvis += 1
            else:
                overflow = True
            # push
            si[k2] = i2
            sd1[k2] = d1
            sv[k2] = v2
            sa[k2] = a2
            sc[k2] = 0
            d = k2
            pushed = True
            break
        if pushed:
            if d == K - 1:
                status = FOUND
                for k in range(K):
                    path_out[k] = si[k]
                break
            continue
        # pop
        if d == 0:
            break
        d -= 1
    # clear
    if overflow:
        bits[:] = 0
    else:
        for q in range(nvis):
            bits[vlist[q]] = np.uint64(0)
    return status, expansions


@njit(cache=True)
def path_cost_kernel(cells, v0, a0, ego_len, fr, rr, yf, cnt, ds, dt, lim, w, courteous, fol, table, fparams):
    """Cost of a lattice path (same terms as the DP); inf if it violates a limit or collides."""
    vmin, vmax, amin, amax, jmin, jmax = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    w1, w2, w3, w4, w5, vstar, dc = w[0], w[1], w[2], w[3], w[4], w[5], w[6]
    K = cells.shape[0]
    kv = ds / dt
    inv_dt = 1.0 / dt
    if cells[0] != 0:
        return INF
    if _node_cost(_min_gap(0.0, ego_len, fr, rr, yf, cnt, 0), w1, w2, dc) == INF:
        return INF
    v = v0
    a = a0
    total = 0.0
    for k in range(1, K):
        v2 = (cells[k] - cells[k - 1]) * kv
        a2 = (v2 - v) * inv_dt
        j2 = (a2 - a) * inv_dt
        if (v2 < vmin - TOL or v2 > vmax + TOL or a2 < amin - TOL or a2 > amax + TOL
                or j2 < jmin - TOL or j2 > jmax + TOL):
            return INF
        nc = _node_cost(_min_gap(cells[k] * ds, ego_len, fr, rr, yf, cnt, k), w1, w2, dc)
        if nc == INF:
            return INF
        dv = v2 - vstar
        total += dt * (nc + w3 * dv * dv + w4 * a2 * a2 + w5 * j2 * j2)
        if courteous and cells[k] * ds > fol[3][0]:
            total += dt * _courtesy_cost(_imposed(cells[k] * ds, v2, a2, k, dt, ego_len, fol, table, fparams), w)
        v = v2
        a = a2
    return total


class STLattice:
    """Reusable lattice solver: work arrays and the exact-search bitset are allocated once. ``follower``: the
    follower's reaction (merge_world.courtesy.FollowerReaction) that the courtesy cost reads; needed when the
    spec's courtesy weights are not 0."""

    def __init__(self, spec: LatticeSpec = LatticeSpec(), follower=None):
        self.spec = spec
        if spec.courtesy and follower is None:
            raise ValueError("the lattice's courtesy cost needs the follower's reaction model")
        self.follower = follower
        K, n = spec.n_layers, spec.n_cells
        self.lim, self.w = spec.arrays()
        self.cost = np.empty((K, n))
        self.vel = np.empty((K, n))
        self.acc = np.empty((K, n))
        self.par = np.empty((K, n), dtype=np.int64)
        self.stamp = np.zeros((K, n), dtype=np.int64)
        self.ncost = np.empty((K, n))
        self.nstamp = np.zeros((K, n), dtype=np.int64)
        self.call_id = 0        # stamps the node costs of one solve
        self.pass_id = 0        # stamps the nodes of one DP pass
        self.pick = np.empty(max(GUIDE_BUCKETS, 1), dtype=np.int64)
        w_ok = bool(np.all(self.w[[0, 1, 2, 3, 4, 7, 9]] >= 0))
        self.guide_buckets = GUIDE_BUCKETS if w_ok else 0   # the bound needs step costs >= 0
        n_states = K * n * spec.n_v * spec.n_a
        self.bits = np.zeros((n_states + 63) // 64, dtype=np.uint64)
        self.vlist = np.empty(1 << 22, dtype=np.int64)
        self.path = np.zeros(K, dtype=np.int64)
        if follower is not None:
            self.table, self.fparams = follower.table, follower.params
        else:   # courtesy off: the kernels take (and never read) a table
            self.table, self.fparams = np.full((1, 1, 1, 1), np.nan, dtype=np.float32), np.zeros(7)

    def _followers(self, cars, K: int):
        """The courtesy inputs of the kernels: (courteous, (fronts, speeds, lengths, [conflict start, range]))."""
        if not self.spec.courtesy or cars is None:
            z = np.zeros((0, K))
            return False, (z, z, np.zeros(0), np.array([0.0, 0.0]))
        front, speed, length, conflict = cars
        return True, (np.ascontiguousarray(front, dtype=np.float64).reshape(-1, K),
                      np.ascontiguousarray(speed, dtype=np.float64).reshape(-1, K),
                      np.ascontiguousarray(length, dtype=np.float64).reshape(-1),
                      np.array([float(conflict), float(self.follower.model.range)]))

    @staticmethod
    def _follows(courteous: bool, fol, ego_len: float, n: int) -> np.ndarray:
        """Which obstacles are followers that yield: with the courtesy cost on, the cars behind the ego's rear at
        layer 0 (the obstacles are the cars in ``fol``'s order). A car beside or ahead of the ego stays an obstacle
        whatever the ego does: passing it is a collision, not the car's to avoid."""
        if not courteous:
            return np.zeros(n, dtype=np.bool_)
        return fol[0][:, 0] <= -ego_len

    def solve(self, v0: float, a0: float, ego_len: float, front: np.ndarray, rear: np.ndarray, on: np.ndarray,
              exact_fallback: bool = True, force_exact: bool = False,
              max_expansions: int = 50_000_000, cars=None) -> LatticeResult:
        """front, rear: (n_obstacles, n_layers) relative route interval of each obstacle per layer, on: bool mask
        (the obstacle is on the ego's route).  ``cars``: (fronts (M, K), speeds (M, K), lengths (M,), conflict start)
        of every predicted car relative to the ego's s, for the courtesy cost.  Returns the best DP path, or the
        exact search's feasible path."""
        sp = self.spec
        K = sp.n_layers
        courteous, fol = self._followers(cars, K)
        front = np.ascontiguousarray(front, dtype=np.float64).reshape(-1, K)
        rear = np.ascontiguousarray(rear, dtype=np.float64).reshape(-1, K)
        on = np.ascontiguousarray(on, dtype=np.bool_).reshape(-1, K)
        fr, rr, yf, cnt = _compact(front, rear, on, self._follows(courteous, fol, ego_len, front.shape[0]))
        self.call_id += 1
        cid = self.call_id
        t0 = time.perf_counter()
        status, cost, passes, bound = NO_PATH, INF, 0, INF
        if not force_exact:
            def dp(buckets: int, bound: float):
                self.pass_id += 1
                return _dp_kernel(float(v0), float(a0), float(ego_len), fr, rr, yf, cnt, K, sp.n_cells, sp.ds,
                                  sp.dt, self.lim, self.w, self.cost, self.vel, self.acc, self.par,
                                  self.stamp, self.ncost, self.nstamp, self.pass_id, self.path,
                                  courteous, fol, self.table, self.fparams, cid, buckets, bound, self.pick)
            passes = 1
            if self.guide_buckets:   # the guide's path cost bounds the DP (module docstring: the same answer)
                guided, guide_cost = dp(self.guide_buckets, INF)
                bound, passes = (guide_cost if guided == FOUND else INF), 2
            status, cost = dp(0, bound)
            if bound < INF and not (status == FOUND and cost <= bound):
                status, cost = dp(0, INF)
                passes = 3
        t1 = time.perf_counter()
        if status == FOUND:
            cells = self.path.copy()
            return LatticeResult(True, "dp", status, cells, cells * sp.ds, float(cost), (t1 - t0) * 1e3, 0.0,
                                 dp_passes=passes, dp_bound=bound)
        if status == START_COLLIDES or not (exact_fallback or force_exact):
            return LatticeResult(False, "none", status, None, None, INF, (t1 - t0) * 1e3, 0.0, dp_passes=passes,
                                 dp_bound=bound)
        status, nexp = _exact_kernel(float(v0), float(a0), float(ego_len), fr, rr, yf, cnt, K, sp.n_cells, sp.ds,
                                     sp.dt, self.lim, sp.n_v, sp.d2_min, sp.n_a, self.bits, self.vlist,
                                     self.ncost, self.nstamp, cid, self.w, self.path, max_expansions)
        t2 = time.perf_counter()
        if status == FOUND:
            cells = self.path.copy()
            cost = path_cost_kernel(cells, float(v0), float(a0), float(ego_len), fr, rr, yf, cnt, sp.ds, sp.dt,
                                    self.lim, self.w, courteous, fol, self.table, self.fparams)
            return LatticeResult(True, "exact_search", status, cells, cells * sp.ds, float(cost),
                                 (t1 - t0) * 1e3, (t2 - t1) * 1e3, int(nexp), dp_passes=passes, dp_bound=bound)
        return LatticeResult(False, "none", status, None, None, INF, (t1 - t0) * 1e3, (t2 - t1) * 1e3, int(nexp),
                             dp_passes=passes, dp_bound=bound)

    def path_cost(self, cells, v0, a0, ego_len, front, rear, on, cars=None) -> float:
        K = self.spec.n_layers
        courteous, fol = self._followers(cars, K)
        front = np.ascontiguousarray(front, dtype=np.float64).reshape(-1, K)
        fr, rr, yf, cnt = _compact(front, np.ascontiguousarray(rear, dtype=np.float64).reshape(-1, K),
                                   np.ascontiguousarray(on, dtype=np.bool_).reshape(-1, K),
                                   self._follows(courteous, fol, ego_len, front.shape[0]))
        return float(path_cost_kernel(np.asarray(cells, dtype=np.int64), float(v0), float(a0), float(ego_len),
                                      fr, rr, yf, cnt, self.spec.ds, self.spec.dt, self.lim, self.w, courteous, fol,
                                      self.table, self.fparams))


# the kernels that call merge_world.courtesy: recompiled when it changes (merge_world.jit_cache)
drop_stale([_imposed, _dp_kernel, path_cost_kernel], courtesy)
