"""Prediction model f-hat: deterministic, deliberately simpler than SUMO's Krauss model (and independent of SUMO).

Rule, applied to every highway car at each internal step h (``PredictionParams.dt``, 0.1 s):
- the leader of a car is the next car ahead of it in s (the ego is ignored: static prediction, as in the paper);
- if its bumper gap to the leader is below ``v * headway + standstill`` (1.0 s, 2 m) and it is faster than the
  leader, it decelerates at ``min(max_decel, needed)`` (4 m/s^2) where ``needed = (v - v_leader) / h`` brings it to
  the leader's speed in one step;
- otherwise it keeps its speed.  Cars never accelerate; speed >= 0; ``s += v_new * h`` (same integration as the ego).

``step_world`` is f-hat(x, u): the others advance one tick with the rule above (in sub-steps of h when the tick is
a multiple of it, so that it agrees with ``predict_obstacles``) and the ego under the jerk u with exactly the
simulator bridge's integration (``kinematics.ego_step``). ``rollout_world`` chains n ticks of it (Algorithm 1's
rollout), with the cars' motion over all n ticks predicted at once. The parameters and the ego's limits come from
the shared vehicle model (``merge_world.vehicle``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import kinematics as _kinematics
from .config import check
from .world import WorldSnapshot, car_columns, is_validated, mark_valid, predicted_snapshot


@dataclass(frozen=True)
class PredictionParams:
    dt: float = 0.1           # s, internal integration step (divides the 0.2 s tick and the 0.3 s lattice step)
    headway: float = 1.0      # s
    standstill: float = 2.0   # m
    max_decel: float = 4.0    # m/s^2

    def __post_init__(self) -> None:
        check(0 < self.dt <= 1.0, "prediction dt must be in (0, 1] s")
        check(self.headway >= 0 and self.standstill >= 0 and self.max_decel >= 0,
              "prediction headway, standstill and max_decel must be >= 0")


@njit(cache=True)
def ego_step_nb(s, v, a, jerk, dt, v_min, v_max, a_min, a_max, j_min, j_max):
    """The compiled twin of kinematics.ego_step, for the numba kernels (same integration)."""
    j = min(max(jerk, j_min), j_max)
    a1 = min(max(a + j * dt, a_min), a_max)
    v1 = min(max(v + a1 * dt, v_min), v_max)
    a1 = (v1 - v) / dt
    s1 = s + v1 * dt
    return s1, v1, a1, (a1 - a) / dt


@njit(cache=True)
def _advance(s, v, length, h, headway, standstill, max_decel):
    """One step of the rule, in place.  Leaders are found by sorting on s (ties: by index)."""
    n = s.shape[0]
    if n == 0:
        return
    order = np.argsort(s, kind="mergesort")
    newv = v.copy()
    for r in range(n - 1):
        i = order[r]
        ld = order[r + 1]
        gap = (s[ld] - length[ld]) - s[i]
        if gap < v[i] * headway + standstill and v[i] > v[ld]:
            dec = min(max_decel * h, v[i] - v[ld])
            newv[i] = max(v[i] - dec, 0.0)
    for i in range(n):
        v[i] = newv[i]
        s[i] += newv[i] * h


@njit(cache=True)
def predict_grid(s0, v0, length, n_steps, h, headway, standstill, max_decel):
    """Predicted (s, v) of every car at t = 0, h, ..., n_steps*h: arrays of shape (n_cars, n_steps + 1)."""
    n = s0.shape[0]
    S = np.empty((n, n_steps + 1))
    V = np.empty((n, n_steps + 1))
    s = s0.copy()
    v = np.maximum(v0, 0.0)
    for i in range(n):
        S[i, 0] = s[i]
        V[i, 0] = v[i]
    for k in range(1, n_steps + 1):
        _advance(s, v, length, h, headway, standstill, max_decel)
        for i in range(n):
            S[i, k] = s[i]
            V[i, k] = v[i]
    return S, V


@njit(cache=True)
def sample_grid(S, V, h, times):
    """Linear interpolation of the h-grid prediction at arbitrary times (exact at grid points)."""
    n = S.shape[0]
    m = times.shape[0]
    last = S.shape[1] - 1
    So = np.empty((n, m))
    Vo = np.empty((n, m))
    for c in range(m):
        x = times[c] / h
        k = int(np.floor(x + 1e-9))
        if k >= last:
            k = last
            f = 0.0
        else:
            f = x - k
            if f < 1e-9:
                f = 0.0
        for i in range(n):
            if f == 0.0:
                So[i, c] = S[i, k]
                Vo[i, c] = V[i, k]
            else:
                So[i, c] = S[i, k] + f * (S[i, k + 1] - S[i, k])
                Vo[i, c] = V[i, k] + f * (V[i, k + 1] - V[i, k])
    return So, Vo


@njit(cache=True)
def _predicted_cars(S, V, n, n_sub, dt, x_0, s0, y0, length):
    """The cars of a rollout's x_1..x_n from the h-grid prediction, as rows sorted by s (ties: x_0's order): the
    order (n, M) and the columns (s, speed, accel, length, x, y), each (n, M); a car's acceleration is its speed
    change over the tick, its x moves with its s (the highway is straight along +x), its y and length stay."""
    M = S.shape[0]
    order = np.empty((n, M), dtype=np.int64)
    cols = np.empty((6, n, M))
    for i in range(n):
        k = (i + 1) * n_sub
        o = np.argsort(S[:, k], kind="mergesort")
        for r in range(M):
            c = o[r]
            order[i, r] = c
            cols[0, i, r] = S[c, k]
            cols[1, i, r] = V[c, k]
            cols[2, i, r] = (V[c, k] - V[c, k - n_sub]) / dt
            cols[3, i, r] = length[c]
            cols[4, i, r] = x_0[c] + (S[c, k] - s0[c])
            cols[5, i, r] = y0[c]
    return order, cols


def _grid_steps(t_end: float, h: float) -> int:
    return int(np.ceil(t_end / h - 1e-9))


def predict_obstacles(snapshot: WorldSnapshot, times, params: PredictionParams = PredictionParams()):
    """Predicted front s and speed of every car in ``snapshot.others`` (in that order) at ``times`` (s from now).

    Returns (s_pred, v_pred, length), s_pred and v_pred of shape (n_cars, n_times), length of shape (n_cars,).
    """
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if times.size and (not np.all(np.isfinite(times)) or np.min(times) < 0):
        raise ValueError("times must be finite and >= 0")
    s0, v0, _, length = snapshot.arrays()
    h = params.dt
    n_steps = _grid_steps(float(times.max()) if times.size else 0.0, h)
    S, V = predict_grid(s0, v0, length, n_steps, h, params.headway, params.standstill, params.max_decel)
    So, Vo = sample_grid(S, V, h, times)
    return So, Vo, length


def step_world(snapshot: WorldSnapshot, jerk: float, dt: float = 0.2, model=None) -> WorldSnapshot:
    """f-hat(x, u): the world one tick later under the ego jerk command ``jerk``."""
    states, _, _, _ = rollout_world(snapshot, 1, lambda i, x: jerk, dt, model)
    return states[1]


def rollout_world(x0: WorldSnapshot, n: int, jerk_of, dt: float | None = None, model=None, stop_when=None):
    """x_0..x_n under f-hat, the ego driven by ``jerk_of(i, x_i)`` (the command at x_i).

    ``model``: the vehicle model (``merge_world.vehicle.VehicleModel``: the ego's limits, f-hat's parameters;
    default the paper's). Returns (states, commands, applied jerks, stopped): ``stop_when(x_i)`` true ends the
    rollout at x_i (i >= 1).
    The prediction is static (the other cars do not react to the ego), so their motion over all n ticks is one
    ``predict_grid`` call and x_i's cars sit exactly on the grid the planner itself predicts from x_0.
    """
    if model is None:
        from .vehicle import PAPER_MODEL as model
    pred = model.prediction
    dt = x0.dt if dt is None else dt
    h = pred.dt
    n_sub = int(round(dt / h))
    if not (n_sub >= 1 and abs(n_sub * h - dt) < 1e-9):
        n_sub, h = 1, dt
    others = x0.others
    if others:
        s0, v0, _, length, x_0, y0 = car_columns(x0)
        S, V = predict_grid(s0, v0, length, n * n_sub, h, pred.headway, pred.standstill, pred.max_decel)
        order, cols = _predicted_cars(S, V, n, n_sub, dt, x_0, s0, y0, length)
        cols.flags.writeable = False   # the states' car columns (views of it)
        ids = [o.id for o in others]
    limits = model.limits
    states, commands, applied = [x0], [], []
    valid = is_validated(x0)
    fixed = {"episode_id": x0.episode_id, "merge_s": x0.merge_s, "goal_s": x0.goal_s, "dt": x0.dt,
             "sensor_range": x0.sensor_range, "path": x0.path, "conflict_s": x0.conflict_s}
    for i in range(1, n + 1):
        x = states[-1]
        u = float(jerk_of(i - 1, x))
        ego = x.ego
        s1, v1, a1, j1 = _kinematics.ego_step(ego.s, ego.speed, ego.accel, u, dt, limits)
        step = dict(fixed, time=x.time + dt, tick=x.tick + 1, ego=ego.moved(s1 - ego.s, v1, a1, x.path))
        if others:   # the cars as columns sorted by s (their VehicleStates only if someone reads them)
            nxt = predicted_snapshot(step, ids, order[i - 1], tuple(cols[:, i - 1]))
        else:
            nxt = WorldSnapshot.of_fields(others=(), **step)
        if valid and math.isfinite(s1 + v1 + a1):   # f-hat of a valid snapshot under a finite command is valid
            mark_valid(nxt)                          # (the same cars, finite, speeds >= 0): not checked again
        states.append(nxt)
        commands.append(u)
        applied.append(j1)
        if stop_when is not None and stop_when(nxt):
            return states, commands, applied, True
    return states, commands, applied, False
