"""The report's figures (matplotlib, Agg backend). Per episode: the S-T diagram, speed / acceleration / jerk, the
rule timeline. Across episodes or agents (a recording and an evaluate --json share these): outcome rates, the
time-to-merge and mean-|jerk| distributions, the ticks by rule, the paired differences against a baseline agent.
Each function returns a Figure, or None when there is nothing to draw; ``png`` renders one and closes it.

The obstacles of the S-T diagram are the project's own: f-hat (merge_world.prediction) drawn by the S-T graph
tool's ``draw_predicted_obstacles``, with the vehicle model the recorded run had.
"""
from __future__ import annotations

import io

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from merge_offline.plot_st_graph import draw_predicted_obstacles  # noqa: E402
from merge_world.kinematics import EgoLimits  # noqa: E402
from merge_world.prediction import PredictionParams  # noqa: E402

from .recording import NO_DECISION, EpisodeTrace  # noqa: E402
from .summary import OUTCOME_ORDER, PAIRED_METRICS, GroupSummary, PairedDifferences, mean  # noqa: E402

DPI = 100
CONTROLLER_COLORS = {"rl": "tab:orange", "st": "tab:blue", "fallback": "tab:red"}
# Algorithm 1's rules in its order, then the pass-through and missing-input reasons
RULE_ORDER = ("rl_safe", "rl_unavailable", "rl_rollout_unsafe", "rl_rollout_discourteous", "rl_terminal_unsafe", "rl_standing_still",
              "rl_too_slow", "st_strictly_better", "rl_terminal_unanswered", "rl_missing", "st_missing", "st_only", "rl_only",
              "bridge_fallback", NO_DECISION)
_PALETTE = plt.get_cmap("tab20").colors


def rule_color(rule: str):
    """One colour per rule name, the same in every figure of a report (and of every report)."""
    if rule in RULE_ORDER:
        return _PALETTE[(2 * RULE_ORDER.index(rule)) % len(_PALETTE)]
    return _PALETTE[(2 * (sum(map(ord, rule)) % 10) + 1) % len(_PALETTE)]


def ordered_rules(rules) -> list[str]:
    known = [r for r in RULE_ORDER if r in rules]
    return known + sorted(set(rules) - set(known))


def png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def _unique_legend(ax, **kw) -> None:
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), **kw)


# ------------------------------------------------------------------------------------------------- per episode
def st_diagram(ep: EpisodeTrace, ticks: list[int], prediction: PredictionParams = PredictionParams()):
    """The executed path s(t) with, at each of ``ticks``, the ST plan, the RL plan and the obstacles as f-hat
    predicts them from that tick's world state over the ST plan's horizon (how the planner saw them)."""
    fig, ax = plt.subplots(figsize=(9, 5.2))
    t_end = float(ep.time[-1])
    s_top = max(float(ep.s.max()), ep.goal_s)
    for k in ticks:
        t0 = k * ep.dt
        st, rl = ep.st_plans.get(k), ep.rl_plans.get(k)
        horizon = float(st.t[-1]) if st is not None else float(rl.t[-1]) if rl is not None else 5.0
        draw_predicted_obstacles(ax, ep.snapshot(k), np.linspace(0.0, horizon, 101), prediction, t0=t0,
                                 label="predicted obstacles (f-hat)", alpha=0.35)
        ax.axvline(t0, color="0.55", lw=0.7, ls=":")
        ax.annotate(f"tick {k}", (t0, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -12),
                    textcoords="offset points", fontsize=8, color="0.3")
        for plan, color, style, name in ((st, CONTROLLER_COLORS["st"], "-", "ST plan"),
                                         (rl, CONTROLLER_COLORS["rl"], "--", "RL plan")):
            if plan is None:
                continue
            label = name if plan.feasible else f"{name} (infeasible: braking)"
            ax.plot(t0 + plan.t, plan.s, style if plan.feasible else ":", color=color, lw=1.8, label=label, zorder=4)
            ax.plot(t0, plan.s[0], "o", color=color, ms=4, zorder=5)
            t_end = max(t_end, t0 + float(plan.t[-1]))
            s_top = max(s_top, float(plan.s.max()))
    ax.plot(ep.time, ep.s, color="k", lw=1.6, label="executed path", zorder=3)
    ax.axhline(ep.merge_s, color="k", lw=0.8, ls=":", label=f"merge point (s = {ep.merge_s:.1f} m)")
    ax.axhline(ep.goal_s, color="tab:green", lw=0.8, ls="--", label=f"merged (s = {ep.goal_s:.1f} m)")
    ax.set_xlim(0.0, max(t_end, ep.dt))
    ax.set_ylim(min(0.0, float(ep.s.min())) - 5.0, s_top + 15.0)
    ax.set_xlabel("t (s since the episode's start)")
    ax.set_ylabel("s along the ego's route (m)")
    ax.set_title(f"Episode {ep.episode_id}: S-T diagram, plans and predicted obstacles at ticks "
                 f"{', '.join(map(str, ticks)) or '(none)'}", fontsize=10)
    ax.grid(alpha=0.3)
    _unique_legend(ax, loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def motion_figure(ep: EpisodeTrace, limits: EgoLimits = EgoLimits()):
    """Speed, acceleration and jerk over the episode: the applied jerk (acceleration differences, what the episode
    metrics count) and the commanded jerk of each tick, with the vehicle model's limits."""
    fig, (ax_v, ax_a, ax_j) = plt.subplots(3, 1, figsize=(9, 6.4), sharex=True)
    t = ep.time
    ax_v.plot(t, ep.v, color="k", lw=1.4)
    ax_v.set_ylabel("speed (m/s)")
    ax_a.plot(t, ep.a, color="k", lw=1.4)
    for lim in (limits.accel_min, limits.accel_max):
        ax_a.axhline(lim, color="tab:red", lw=0.8, ls="--")
    ax_a.set_ylabel("accel. (m/s²)")
    jerk = ep.applied_jerk()
    if jerk.size:
        ax_j.step(t[:-1], jerk, where="post", color="k", lw=1.2, label="applied (from the acceleration)")
    cmd_ticks = sorted(ep.commanded_jerk)
    if cmd_ticks:
        ax_j.plot(np.array(cmd_ticks) * ep.dt, [ep.commanded_jerk[k] for k in cmd_ticks], ".", color="tab:purple",
                  ms=4, label="commanded")
    for lim in (limits.jerk_min, limits.jerk_max):
        ax_j.axhline(lim, color="tab:red", lw=0.8, ls="--", label="vehicle model limits")
    ax_j.set_ylabel("jerk (m/s³)")
    ax_j.set_xlabel("t (s since the episode's start)")
    _unique_legend(ax_j, loc="lower right", fontsize=8, ncol=3)
    at_merge = np.nonzero(ep.s >= ep.merge_s)[0]
    for ax in (ax_v, ax_a, ax_j):
        ax.grid(alpha=0.3)
        if at_merge.size:
            ax.axvline(t[at_merge[0]], color="0.4", lw=0.8, ls=":")
    if at_merge.size:
        ax_v.annotate("merge point", (t[at_merge[0]], 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                      textcoords="offset points", fontsize=8, color="0.3")
    ax_v.set_title(f"Episode {ep.episode_id}: speed, acceleration, jerk", fontsize=10)
    fig.tight_layout()
    return fig


def _runs(ticks: list[int]) -> list[tuple[int, int]]:
    """Consecutive ticks as (first, count) runs: one bar per run keeps a long episode's figure light."""
    out: list[tuple[int, int]] = []
    for k in ticks:
        if out and out[-1][0] + out[-1][1] == k:
            out[-1] = (out[-1][0], out[-1][1] + 1)
        else:
            out.append((k, 1))
    return out


def rule_timeline(ep: EpisodeTrace):
    """Which rule of Algorithm 1 decided each tick (one row per rule) and whose command it sent (the colour)."""
    ticks = ep.ticks.tolist()
    by_rule: dict[str, dict[str, list[int]]] = {}
    for k in ticks:
        rule = ep.rules.get(k, NO_DECISION)
        by_rule.setdefault(rule, {}).setdefault(ep.controllers.get(k, "none"), []).append(k)
    rules = ordered_rules(by_rule)
    fig, ax = plt.subplots(figsize=(9, 1.6 + 0.42 * len(rules)), layout="constrained")
    for row, rule in enumerate(rules):
        for controller, ks in by_rule[rule].items():
            ax.broken_barh([(k0 * ep.dt, n * ep.dt) for k0, n in _runs(ks)], (row - 0.38, 0.76),
                           color=CONTROLLER_COLORS.get(controller, "0.6"), lw=0)
    counts = {r: sum(len(ks) for ks in by_rule[r].values()) for r in rules}
    ax.set_yticks(range(len(rules)))
    ax.set_yticklabels([f"{r}  ({counts[r]}, {100 * counts[r] / len(ticks):.0f}%)" for r in rules], fontsize=8)
    ax.set_ylim(len(rules) - 0.5, -0.5)
    ax.set_xlim(0.0, (ticks[-1] + 1) * ep.dt)
    ax.set_xlabel("t (s since the episode's start)")
    present = sorted({c for r in by_rule.values() for c in r})
    fig.legend([Patch(color=CONTROLLER_COLORS.get(c, "0.6")) for c in present],
               [f"command: {c}" for c in present], loc="outside lower center", fontsize=8, ncol=len(present))
    ax.set_title(f"Episode {ep.episode_id}: the rule of each tick", fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    return fig


# ------------------------------------------------------------------------------------------------- summaries
def outcome_figure(groups: list[GroupSummary]):
    """Outcome rates per group, with the counts on the bars."""
    outcomes = list(OUTCOME_ORDER) + sorted({o for g in groups for o in g.outcomes} - set(OUTCOME_ORDER))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 + 1.1 * len(outcomes) * max(1, len(groups)) * 0.6), 3.6))
    width = 0.8 / max(1, len(groups))
    x = np.arange(len(outcomes))
    colors = group_colors(g.label for g in groups)
    for i, g in enumerate(groups):
        rates = [100 * g.rate(o) for o in outcomes]
        bars = ax.bar(x + (i - (len(groups) - 1) / 2) * width, rates, width, label=f"{g.label} ({g.episodes})",
                      color=colors[g.label])
        for b, o in zip(bars, outcomes):
            ax.annotate(f"{g.outcomes.get(o, 0)}/{g.episodes}", (b.get_x() + b.get_width() / 2, b.get_height()),
                        xytext=(0, 2), textcoords="offset points", ha="center", fontsize=7)
    ax.set_xticks(x)
    ax.set_xticklabels(outcomes)
    ax.set_ylabel("episodes (%)")
    ax.set_ylim(0, 112)
    ax.set_title("Outcomes", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def group_colors(labels) -> dict[str, str]:
    """One colour per group (agent), by its place among all groups: the same agent has the same colour in the
    outcome, distribution and paired figures."""
    return {label: f"C{i % 10}" for i, label in enumerate(labels)}


def _strip(ax, values_by_label: dict[str, list[float]], ylabel: str, zero_line: bool = False,
           colors: dict[str, str] | None = None) -> None:
    """Box plot (median, quartiles) plus every value as a jittered dot and the mean as a diamond, per label."""
    labels = list(values_by_label)
    colors = colors or group_colors(labels)
    rng = np.random.default_rng(0)   # the same jitter every time: reports of the same input are identical
    data = [values_by_label[k] for k in labels]
    drawn = [i for i, d in enumerate(data) if d]
    if drawn:
        ax.boxplot([data[i] for i in drawn], positions=drawn, widths=0.5, showfliers=False,
                   medianprops={"color": "k"})
    for i, d in enumerate(data):
        if d:
            ax.plot(i + rng.uniform(-0.15, 0.15, len(d)), d, ".", color=colors[labels[i]], alpha=0.6, ms=5)
            ax.plot(i, mean(d), "D", color="k", ms=5)
        else:
            ax.annotate("none", (i, 0.5), xycoords=("data", "axes fraction"), ha="center", fontsize=8, color="0.4")
    if zero_line:
        ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels([f"{k}\n(n={len(d)})" for k, d in zip(labels, data)], fontsize=8)
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)


def distribution_figure(groups: list[GroupSummary]):
    """Time to merge (merged episodes) and mean |jerk| per episode, per group."""
    fig, (ax_t, ax_j) = plt.subplots(1, 2, figsize=(max(7.0, 2.0 + 1.6 * len(groups)), 3.8))
    _strip(ax_t, {g.label: g.time_to_merge for g in groups}, "time to merge (s)")
    _strip(ax_j, {g.label: g.mean_abs_jerk for g in groups}, "mean |jerk| (m/s³)")
    ax_t.set_title("Time to merge (merged episodes)", fontsize=10)
    ax_j.set_title("Mean |jerk| per episode (◆ mean)", fontsize=10)
    fig.tight_layout()
    return fig


def rule_share_figure(shares: dict[str, dict[str, int]]):
    """Share of the ticks each rule decided, one stacked bar per label; None when no label has rules."""
    shares = {k: v for k, v in shares.items() if v and sum(v.values()) > 0}
    if not shares:
        return None
    rules = ordered_rules({r for v in shares.values() for r in v})
    fig, ax = plt.subplots(figsize=(9, 2.0 + 0.45 * len(shares)), layout="constrained")
    labels = list(shares)
    left = np.zeros(len(labels))
    for rule in rules:
        pct = np.array([100 * shares[k].get(rule, 0) / sum(shares[k].values()) for k in labels])
        ax.barh(range(len(labels)), pct, left=left, color=rule_color(rule), label=rule, height=0.6)
        for i, (p, l0) in enumerate(zip(pct, left)):
            if p >= 6:
                ax.text(l0 + p / 2, i, f"{p:.0f}%", ha="center", va="center", fontsize=7)
        left += pct
    ax.set_yticks(range(len(labels)))
    ax.set_yticklabels([f"{k} ({sum(shares[k].values())} ticks)" for k in labels], fontsize=8)
    ax.set_ylim(len(labels) - 0.5, -0.5)
    ax.set_xlim(0, 100)
    ax.set_xlabel("ticks (%)")
    ax.set_title("Ticks by rule (the command's reason)", fontsize=10)
    fig.legend(fontsize=7, loc="outside lower center", ncol=min(6, len(rules)))
    return fig


def paired_figure(pairs: list[PairedDifferences], colors: dict[str, str] | None = None):
    """Per seed, agent minus baseline: mean |jerk| and time to merge (below zero: the agent is smoother / faster).
    ``colors``: the agents' colours of the other summary figures (group_colors of every group)."""
    if not pairs:
        return None
    fig, axes = plt.subplots(1, len(PAIRED_METRICS), figsize=(max(7.0, 2.0 + 1.8 * len(pairs)), 3.8))
    for ax, (metric, name) in zip(axes, PAIRED_METRICS.items()):
        _strip(ax, {p.agent: p.diffs[metric] for p in pairs}, f"Δ {name}", zero_line=True, colors=colors)
        ax.set_title(f"{name}: agent − {pairs[0].baseline}, same seeds", fontsize=10)
    fig.tight_layout()
    return fig
