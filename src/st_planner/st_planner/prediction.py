"""Prediction model f-hat: deterministic, deliberately simpler than SUMO's Krauss model (and independent of SUMO).

Rule, applied to every highway car at each internal step h (``config.prediction_dt``, 0.1 s):
- the leader of a car is the next car ahead of it in s (the ego is ignored: static prediction, as in the paper);
- if its bumper gap to the leader is below ``v * 1.0 s + 2 m`` and it is faster than the leader, it decelerates at
  ``min(4 m/s^2, needed)`` where ``needed = (v - v_leader) / h`` brings it to the leader's speed in one step;
- otherwise it keeps its speed.  Cars never accelerate; speed >= 0; ``s += v_new * h`` (same integration as the ego).

``step_world`` is f-hat(x, u): the others advance one tick with the rule above (in sub-steps of ``prediction_dt``
when the tick is a multiple of it, so that it agrees with ``predict_obstacles``) and the ego under the jerk u with
exactly the simulator bridge's integration (``ego_step``).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from numba import njit

from sumo_bridge import kinematics as _kinematics
from sumo_bridge.kinematics import EgoLimits
from sumo_bridge.world import WorldSnapshot

from .config import PAPER_LIMITS, STPlannerConfig


def ego_step(s: float, v: float, a: float, jerk: float, dt: float = 0.2, limits=PAPER_LIMITS):
    """One ego tick, exactly as the simulator bridge integrates it (sumo_bridge.kinematics.ego_step)."""
    return _kinematics.ego_step(s, v, a, float(jerk), dt, EgoLimits(limits.v_max, limits.a_min, limits.a_max,
                                                                    limits.j_min, limits.j_max, limits.v_min))


@njit(cache=True)
def ego_step_nb(s, v, a, jerk, dt, v_min, v_max, a_min, a_max, j_min, j_max):
    """The compiled twin of sumo_bridge.kinematics.ego_step, for the numba kernels (same integration)."""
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


def _grid_steps(t_end: float, h: float) -> int:
    return int(np.ceil(t_end / h - 1e-9))


def predict_obstacles(snapshot: WorldSnapshot, times, config: STPlannerConfig | None = None):
    """Predicted front s and speed of every car in ``snapshot.others`` (in that order) at ``times`` (s from now).

    Returns (s_pred, v_pred, length), s_pred and v_pred of shape (n_cars, n_times), length of shape (n_cars,).
    """
    cfg = config or _DEFAULT_CONFIG
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if times.size and (not np.all(np.isfinite(times)) or np.min(times) < 0):
        raise ValueError("times must be finite and >= 0")
    s0, v0, _, length = snapshot.arrays()
    h = cfg.prediction_dt
    n_steps = _grid_steps(float(times.max()) if times.size else 0.0, h)
    S, V = predict_grid(s0, v0, length, n_steps, h, cfg.pred_headway, cfg.pred_standstill, cfg.pred_max_decel)
    So, Vo = sample_grid(S, V, h, times)
    return So, Vo, length


_DEFAULT_CONFIG = STPlannerConfig(warmup=False)


def step_world(snapshot: WorldSnapshot, jerk: float, dt: float = 0.2,
               config: STPlannerConfig | None = None) -> WorldSnapshot:
    """f-hat(x, u): the world one tick later under the ego jerk command ``jerk``."""
    cfg = config or _DEFAULT_CONFIG
    ego = snapshot.ego
    s1, v1, a1, _ = ego_step(ego.s, ego.speed, ego.accel, jerk, dt, cfg.limits)
    new_ego = ego.moved(s1 - ego.s, v1, a1, snapshot.path)
    others = snapshot.others
    if others:
        s0, v0, _, length = snapshot.arrays()
        h = cfg.prediction_dt
        n_sub = int(round(dt / h))
        if n_sub >= 1 and abs(n_sub * h - dt) < 1e-9:
            S, V = predict_grid(s0, v0, length, n_sub, h, cfg.pred_headway, cfg.pred_standstill,
                                cfg.pred_max_decel)
        else:
            S, V = predict_grid(s0, v0, length, 1, dt, cfg.pred_headway, cfg.pred_standstill,
                                cfg.pred_max_decel)
        moved = [o.moved(float(S[i, -1] - o.s), float(V[i, -1]), float((V[i, -1] - V[i, 0]) / dt))
                 for i, o in enumerate(others)]
        moved.sort(key=lambda o: o.s)
        others = tuple(moved)
    return replace(snapshot, time=snapshot.time + dt, tick=snapshot.tick + 1, ego=new_ego, others=others)
