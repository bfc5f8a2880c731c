"""Draw the S-T graph of one planning instance (like the paper's Figure 2): the predicted obstacles as the ego's
route sees them, the DP lattice path and the QP plan. The instance is the ST agent's own state at --tick of the
episode (--traffic, --seed).

    source scripts/env.sh && python scripts/plot_st_graph.py --traffic heavy --seed 0 --tick 40 --out st_graph.png
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from merge_world.cli import at_least  # noqa: E402
from merge_world.prediction import PredictionParams, predict_obstacles  # noqa: E402


def draw_predicted_obstacles(ax, snap, t, params: PredictionParams = PredictionParams(), t0: float = 0.0,
                             s_ref: float = 0.0, label: str | None = "predicted obstacles", color: str = "tab:red",
                             alpha: float = 0.6) -> int:
    """Fill each car's predicted occupancy of the ego's route as the ST planner sees it: f-hat from ``snap`` at
    times ``t`` (s from the snapshot), the part [max(s - length, merge_s), s] past the merge point only (a car
    before it is no obstacle: world.route_gap's rule). Drawn at t0 + t and s - s_ref; returns the bands drawn."""
    t = np.asarray(t, dtype=float)
    S, _, L = predict_obstacles(snap, t, params)
    drawn = 0
    for i in range(S.shape[0]):
        on = S[i] > snap.merge_s
        if not on.any():
            continue
        lo = np.maximum(S[i] - L[i], snap.merge_s) - s_ref
        ax.fill_between(t0 + t, np.where(on, lo, np.nan), np.where(on, S[i] - s_ref, np.nan), color=color,
                        alpha=alpha, lw=0, label=label if drawn == 0 else None)
        drawn += 1
    return drawn


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--traffic", default="heavy")
    ap.add_argument("--seed", type=at_least(0), default=0)
    ap.add_argument("--tick", type=int, default=40, help="tick of the episode to plan at")
    ap.add_argument("--out", type=Path, default=Path("runs/st_graph.png"))
    a = ap.parse_args(argv)
    from st_planner.planner import STPlanner
    from sumo_bridge.simulation import MergeSimulation
    sim, planner = MergeSimulation(), STPlanner()
    snap = sim.reset(a.traffic, a.seed)
    while snap.tick < a.tick:
        res = sim.step(planner.plan(snap).jerk_command)
        snap = res.snapshot
        if res.done:
            raise SystemExit(f"the episode ended at tick {snap.tick} before --tick {a.tick}")
    plan = planner.plan(snap)
    t = np.linspace(0.0, planner.cfg.t_max, 200)
    s0 = snap.ego.s
    fig, ax = plt.subplots(figsize=(7, 5))
    draw_predicted_obstacles(ax, snap, t, planner.cfg.prediction, s_ref=s0)
    if plan.lattice_s is not None:
        ax.plot(plan.lattice_t, plan.lattice_s - s0, "o--", color="tab:gray", ms=3, label="DP lattice path")
    ax.plot(plan.t, plan.s - s0, "-", color="tab:blue", lw=2, label=f"QP plan ({plan.source})")
    ax.axhline(snap.merge_s - s0, color="k", lw=0.8, ls=":", label="merge point")
    ax.set_xlabel("t (s from now)")
    ax.set_ylabel("s along the ego's route, relative to the ego (m)")
    ax.set_title(f"S-T graph: {a.traffic}, seed {a.seed}, tick {a.tick}; ego v={snap.ego.speed:.1f} m/s, "
                 f"feasible={plan.feasible}", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), loc="upper left", fontsize=8)
    ax.set_xlim(0, planner.cfg.t_max)
    ax.set_ylim(min(-5, float((plan.s - s0).min()) - 5), max(60, float((plan.s - s0).max()) + 10))
    ax.grid(alpha=0.3)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}: plan source {plan.source}, jerk command {plan.jerk_command:.3f} m/s^3, "
          f"min predicted gap {plan.min_gap:.2f} m")
    sim.close()
    return 0
