"""Helpers shared by the sumo_bridge tests (a uniquely named module, so that it never clashes with other packages'
test helpers; conftest.py puts this folder on sys.path)."""
from __future__ import annotations

import math

import numpy as np

from sumo_bridge.simulation import EGO


def highway_ids(ls) -> list[str]:
    return [v for v in ls.vehicle.getIDList() if v != EGO]


def ks_uniform(u: np.ndarray) -> float:
    """Kolmogorov-Smirnov statistic of samples u against U(0, 1) (hand-written: no scipy needed)."""
    u = np.sort(np.clip(np.asarray(u, dtype=float), 0.0, 1.0))
    n = len(u)
    i = np.arange(1, n + 1)
    return float(max(np.max(i / n - u), np.max(u - (i - 1) / n)))


def ks_limit(n: int) -> float:
    """KS critical value at alpha = 0.01 (asymptotic)."""
    return 1.63 / np.sqrt(n)


def snapshot_key(snap):
    """Everything in a WorldSnapshot that must repeat for the same seed and commands (not the episode id)."""
    return (snap.time, snap.tick, snap.merge_s, snap.goal_s, snap.dt, snap.sensor_range, snap.ego, snap.others)


def metrics_key(metrics) -> dict:
    d = metrics.as_dict()
    d.pop("episode_id")
    return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}
