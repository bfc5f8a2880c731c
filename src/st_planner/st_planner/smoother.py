"""QP smoother: the closest feasible trajectory on the 0.2 s tick grid (OSQP).

Variables z = (s_1..s_N, v_1..v_N, a_1..a_N, j_1..j_N), N = 25 ticks, relative to the current s0 = 0.
Dynamics (equalities), exactly ego_step's integration without its clips:
    a_i = a_{i-1} + j_i dt,   v_i = v_{i-1} + a_i dt,   s_i = s_{i-1} + v_i dt      (a_0 = a0, v_0 = v0, s_0 = 0)
Bounds: v in [v_min, v_max - m], a in [a_min + m, a_max - m], j in [j_min + m, j_max - m] (m = qp_limit_margin
absorbs the solver tolerance) and the corridor lower_i <= s_i <= upper_i.
Objective: sum_i (s_i - s_ref_i)^2 + qp_jerk_weight * sum_i j_i^2.

The sparsity is fixed: the problem is set up once and each solve only updates q, l, u. Every solve warm-starts from
the reference path itself (not from the previous solution) and from the same rho, adapted every
qp_adaptive_rho_interval iterations (fixed rho needed the 4000-iteration cap on about 2% of the combined agent's
solves, and then failed as "solved inaccurate"), so a plan depends on its input alone:
the planner gives the same answer whatever it planned before (the graph and the in-process run agree exactly).  The returned jerk sequence is re-integrated with the exact ``ego_step`` by the caller.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
from numba import njit
import scipy.sparse as sp

from .config import STPlannerConfig


@dataclass
class QPResult:
    ok: bool
    status: str
    jerk: np.ndarray | None   # (N,) j_1..j_N
    iterations: int


class QPSmoother:
    def __init__(self, config: STPlannerConfig):
        self.cfg = config
        N = config.n_ticks
        self.N = N
        dt = config.tick_dt
        m = config.qp_limit_margin
        n = 4 * N
        iS, iV, iA, iJ = 0, N, 2 * N, 3 * N
        self.idx = (iS, iV, iA, iJ)
        P = np.zeros(n)
        P[iS:iS + N] = 2.0
        P[iJ:iJ + N] = 2.0 * config.qp_jerk_weight
        P[iA:iA + N] = 1e-9  # keeps the KKT system comfortably regular
        P[iV:iV + N] = 1e-9
        self.P = sp.diags(P).tocsc()
        rows, cols, vals = [], [], []
        r = 0
        for (x, dx) in ((iA, iJ), (iV, iA), (iS, iV)):
            for i in range(N):
                rows.append(r); cols.append(x + i); vals.append(1.0)
                if i > 0:
                    rows.append(r); cols.append(x + i - 1); vals.append(-1.0)
                rows.append(r); cols.append(dx + i); vals.append(-dt)
                r += 1
        self.n_eq = r
        for c in range(n):
            rows.append(r); cols.append(c); vals.append(1.0)
            r += 1
        self.A = sp.csc_matrix((vals, (rows, cols)), shape=(r, n))
        self.l = np.zeros(r)
        self.u = np.zeros(r)
        b = self.n_eq
        self.row_s = b + iS
        self.l[b + iV:b + iV + N] = config.v_min
        self.u[b + iV:b + iV + N] = config.v_max - m
        self.l[b + iA:b + iA + N] = config.a_min + m
        self.u[b + iA:b + iA + N] = config.a_max - m
        self.l[b + iJ:b + iJ + N] = config.j_min + m
        self.u[b + iJ:b + iJ + N] = config.j_max - m
        self.l[b:b + N] = -1e6
        self.u[b:b + N] = 1e6
        self.q = np.zeros(n)
        self.solver = osqp.OSQP()
        self.solver.setup(self.P, self.q, self.A, self.l, self.u, verbose=False, eps_abs=config.qp_eps_abs,
                          eps_rel=config.qp_eps_rel, max_iter=config.qp_max_iter, polishing=config.qp_polish,
                          warm_starting=True, rho=config.qp_rho,
                          adaptive_rho=config.qp_adaptive_rho_interval > 0,
                          adaptive_rho_interval=config.qp_adaptive_rho_interval)
        self.y0 = np.zeros(r)
        self._rho_adapted = False

    def solve(self, v0: float, a0: float, s_ref: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> QPResult:
        """s_ref, lower, upper: (N,) at ticks 1..N, relative to the current position."""
        bad = _fill_vectors(np.asarray(s_ref, dtype=np.float64), np.asarray(lower, dtype=np.float64),
                            np.asarray(upper, dtype=np.float64), float(v0), float(a0), self.N, self.row_s,
                            self.q, self.l, self.u)
        if bad:
            return QPResult(False, "corridor empty" if bad == 1 else "non-finite reference or corridor", None, 0)
        iS, iV, iA, iJ = self.idx
        N = self.N
        # the extension's own calls: osqp.OSQP's wrappers (derivative caches, a SimpleNamespace of every info field,
        # the +-OSQP_INFTY clip our finite bounds never reach) cost 20 us a solve (osqp pinned in requirements.txt)
        ext = self.solver._solver
        ext.update_data_vec(q=self.q, l=self.l, u=self.u)
        if self._rho_adapted:  # undo the last solve's adaptation: every solve starts from qp_rho
            ext.update_rho(self.cfg.qp_rho)
        ext.warm_start(self._reference_state(v0, a0, np.asarray(s_ref, dtype=np.float64)), self.y0)
        ext.solve()
        info, x = ext.info, ext.solution.x
        self._rho_adapted = info.rho_updates > 0
        status = str(info.status)
        if info.status_val != osqp.SolverStatus.OSQP_SOLVED or x is None or not np.all(np.isfinite(x)):
            return QPResult(False, status, None, int(info.iter))
        return QPResult(True, status, np.array(x[iJ:iJ + N]), int(info.iter))

    def _reference_state(self, v0: float, a0: float, s_ref: np.ndarray) -> np.ndarray:
        """(s, v, a, j) of the reference path by backward differences: the deterministic warm start."""
        return _backward_differences(s_ref, float(v0), float(a0), self.cfg.tick_dt)


@njit(cache=True)
def _fill_vectors(s_ref, lower, upper, v0, a0, N, row_s, q, l, u):
    """The solve's data in place: q = -2 s_ref on s (0 elsewhere); the equality right-hand sides a_1 = a0 + dt j_1,
    v_1 = v0 + dt a_1, s_1 = 0 + dt v_1; the corridor (clipped to +-1e6) on s. 0, or 1 when the corridor is
    empty somewhere, 2 when an input is NaN."""
    for i in range(N):
        if np.isnan(lower[i]) or np.isnan(upper[i]) or np.isnan(s_ref[i]):
            return 2
        if max(lower[i], -1e6) > min(upper[i], 1e6):
            return 1
    q[:] = 0.0
    for i in range(N):
        q[i] = -2.0 * s_ref[i]
        l[row_s + i] = max(lower[i], -1e6)
        u[row_s + i] = min(upper[i], 1e6)
    l[0] = a0
    u[0] = a0
    l[N] = v0
    u[N] = v0
    l[2 * N] = 0.0
    u[2 * N] = 0.0
    return 0


@njit(cache=True)
def _backward_differences(s_ref, v0, a0, dt):
    """(s_1..s_N, v_1..v_N, a_1..a_N, j_1..j_N) with v_i = (s_i - s_{i-1}) / dt from s_0 = 0, a_i and j_i likewise
    from v0 and a0."""
    N = s_ref.shape[0]
    out = np.empty(4 * N)
    s, v, a = 0.0, v0, a0
    for i in range(N):
        v1 = (s_ref[i] - s) / dt
        a1 = (v1 - v) / dt
        out[i] = s_ref[i]
        out[N + i] = v1
        out[2 * N + i] = a1
        out[3 * N + i] = (a1 - a) / dt
        s, v, a = s_ref[i], v1, a1
    return out
