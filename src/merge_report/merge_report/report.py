"""What the report of a recording and the report of evaluate --json results hold: their sections, tables and
figures (the summary sections are built by the same code for both)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import figures
from .evaluation_json import Evaluation
from .html import Figure, Note, Section, Table
from .recording import EpisodeTrace, RunRecording
from .summary import OUTCOME_ORDER, PAIRED_METRICS, GroupSummary, mean, paired_differences, summarize


@dataclass
class Report:
    title: str
    info: list[tuple[str, str]]
    sections: list[Section] = field(default_factory=list)

    def figures(self) -> list[Figure]:
        return [f for s in self.sections for f in s.figures()]


def _figure(fig, name: str, caption: str) -> list:
    """The figure as a block, or nothing when the figure function had nothing to draw."""
    return [] if fig is None else [Figure(name, caption, figures.png(fig))]


def summary_blocks(groups: list[GroupSummary], rule_shares: dict[str, dict[str, int]]) -> list:
    """Outcome rates, time-to-merge and |jerk| distributions and the ticks by rule: the figures a recording's
    summary and an evaluation's share."""
    blocks = _figure(figures.outcome_figure(groups), "summary-outcomes",
                     "Outcomes: the share of episodes that merged, crashed or timed out (count / episodes on the "
                     "bars).")
    blocks += _figure(figures.distribution_figure(groups), "summary-distributions",
                      "Time to merge of the merged episodes and mean |jerk| of every episode: box = quartiles and "
                      "median, dots = episodes, diamond = mean.")
    shares = _figure(figures.rule_share_figure(rule_shares), "summary-rules",
                     "Share of the ticks decided by each rule of Algorithm 1 (the applied command's reason).")
    if not shares:
        return blocks + [Note("No rules recorded: no episode carries the reasons of its commands.")]
    return blocks + [rule_table(rule_shares)] + shares


def rule_table(rule_shares: dict[str, dict[str, int]]) -> Table:
    """Ticks by rule per label (the numbers of the rule-share figure)."""
    labels = [k for k, v in rule_shares.items() if v]
    totals = {k: sum(rule_shares[k].values()) for k in labels}
    rows = []
    for rule in figures.ordered_rules({r for k in labels for r in rule_shares[k]}):
        counts = [rule_shares[k].get(rule, 0) for k in labels]
        rows.append([rule, *(f"{n} ({100 * n / totals[k]:.1f}%)" for n, k in zip(counts, labels))])
    return Table(["ticks by rule", *labels], rows)


# ------------------------------------------------------------------------------------------------- recording
def chosen_ticks(ep: EpisodeTrace, requested: list[int] | None, count: int) -> tuple[list[int], list[int]]:
    """The ticks to draw the plans at: ``requested`` where the episode recorded them (and the others, to name
    them), else ``count`` ticks evenly spaced over the recorded ones, the first tick included."""
    recorded = ep.ticks.tolist()
    if requested:
        have, requested = set(recorded), list(dict.fromkeys(requested))
        return [k for k in requested if k in have], [k for k in requested if k not in have]
    n, count = len(recorded), min(count, len(recorded))
    return sorted({recorded[i * n // count] for i in range(count)}), []


def _metrics_table(ep: EpisodeTrace) -> Table:
    r, c = ep.result or {}, ep.recomputed
    rows = [["outcome", r.get("outcome"), c.outcome], ["ticks", r.get("ticks"), c.ticks]]
    for key, name in (("time_to_merge", "time to merge (s)"), ("mean_abs_jerk", "mean |jerk| (m/s³)"),
                      ("min_gap", "closest gap (m)"), ("max_highway_brake", "strongest highway braking (m/s²)"),
                      ("initial_speed", "initial speed (m/s)")):
        rows.append([name, r.get(key), float(getattr(c, key))])
    for key, name in (("imposed_max_brake", "strongest braking of a car behind the ego (m/s²)"),
                      ("hard_braking_cars", "cars behind the ego braking hard"),
                      ("imposed_at_limit", "a car behind braked at the drivers' limit"),
                      ("follower_standstill", "a car behind brought to a standstill")):
        rows.append([name, r.get(key), getattr(c.imposed, key)])
    rows += [["fallback / rejected commands", f"{r['fallback_commands']} / {r['rejected_commands']}" if r else None,
              None], ["seed, traffic", f"{r['seed']}, {r['traffic_model']}" if r else None, None]]
    return Table(["metric", "recorded (/merge/episode_result)", "recomputed from the world states"], rows)


def episode_section(ep: EpisodeTrace, run: RunRecording, requested: list[int] | None, count: int) -> Section:
    sec = Section(f"episode-{ep.episode_id}", f"Episode {ep.episode_id}", "episode")
    sec.blocks.append(_metrics_table(ep))
    if ep.result is None:
        sec.blocks.append(Note("No /merge/episode_result recorded for this episode (abandoned, or the recording "
                               "stopped first): the metrics are the recomputed ones."))
    for line in ep.mismatches:
        sec.blocks.append(Note(f"recorded and recomputed differ: {line}"))
    for line in ep.recomputed.notes:
        sec.blocks.append(Note(f"recomputation: {line}"))
    ticks, missing = chosen_ticks(ep, requested, count)
    if missing:
        sec.blocks.append(Note(f"ticks not recorded in this episode ({len(ep.ticks)} recorded): "
                               f"{', '.join(map(str, missing))}"))
    stem = f"episode-{ep.episode_id}"
    sec.blocks += _figure(figures.st_diagram(ep, ticks, run.settings.vehicle.prediction), f"{stem}-st",
                          f"S-T diagram at ticks {', '.join(map(str, ticks)) or '(none)'}: the executed path "
                          "(black), and at each of these ticks the ST plan (blue), the "
                          "RL plan (orange, dashed) and the highway cars' occupancy of the ego's route as f-hat "
                          "predicts it from that tick's world state over the ST horizon (red): how the ST planner "
                          "saw them.")
    sec.blocks += _figure(figures.motion_figure(ep, run.settings.vehicle.limits), f"{stem}-motion",
                          "Speed, acceleration and jerk: the applied jerk from the acceleration differences (what "
                          "the episode's mean |jerk| counts) and the jerk commanded for each tick; dashed: the "
                          "vehicle model's limits; dotted: the ego reaches the merge point.")
    sec.blocks += _figure(figures.rule_timeline(ep), f"{stem}-rules",
                          "The rule of Algorithm 1 (/merge/decision) that decided each tick, coloured by whose "
                          "command it sent.")
    return sec


def recording_report(run: RunRecording, requested_ticks: list[int] | None = None, tick_count: int = 4,
                     episode_ids: list[int] | None = None, max_episodes: int = 20) -> Report:
    rows = [ep.metrics() for ep in run.episodes] + [
        {**r, "rules": dict(zip(r["command_reasons"], r["command_reason_counts"]))}
        for r in run.results_without_states]
    ids = [e.episode_id for e in run.episodes]
    info = [("recording", run.path.name), ("agent", run.agent), ("traffic model", run.run.get("traffic_model", "")),
            ("seeds", run.run.get("seeds", "")), ("episodes", str(len(rows))),
            ("code revision", run.run.get("code_revision", "")),
            ("recorded at", run.run.get("recorder_start_time", ""))]
    report = Report(f"Run report: {run.path.name}", info)

    summary = Section("summary", "Summary", "summary")
    summary.blocks.append(Table(
        ["episode", "seed", "outcome", "ticks", "time to merge (s)", "mean |jerk| (m/s³)", "closest gap (m)",
         "fallbacks", "recorded = recomputed"],
        [[r["episode_id"], r["seed"], r["outcome"], r["ticks"], r["time_to_merge"], r["mean_abs_jerk"],
          r["min_gap"], r.get("fallback_commands"), _agreement(run, r["episode_id"])] for r in rows]))
    group = summarize(run.agent, rows)
    summary.blocks.append(_group_table([group]))
    shares = {f"episode {r['episode_id']}": r["rules"] for r in rows}
    if len(rows) > 1:
        shares["all episodes"] = group.rules
    summary.blocks += summary_blocks([group], shares)
    for r in run.results_without_states:
        summary.blocks.append(Note(f"episode {r['episode_id']}: a result but no world states recorded"))
    if run.skipped_types:
        summary.blocks.append(Note("not decoded: " + "; ".join(f"{k}: {v}" for k, v in run.skipped_types.items())))
    report.sections.append(summary)

    drawn = [i for i in ids if episode_ids is None or i in episode_ids]
    unknown = sorted(set(episode_ids or []) - set(ids))
    if unknown:
        summary.blocks.append(Note(f"episodes asked for but not recorded: {', '.join(map(str, unknown))}"))
    if len(drawn) > max_episodes:
        summary.blocks.append(Note(f"{len(drawn)} episodes; the first {max_episodes} are drawn (--max-episodes, "
                                   f"--episodes)"))
        drawn = drawn[:max_episodes]
    for ep in run.episodes:
        if ep.episode_id in drawn:
            report.sections.append(episode_section(ep, run, requested_ticks, tick_count))
    return report


def _agreement(run: RunRecording, episode_id: int) -> str:
    ep = next((e for e in run.episodes if e.episode_id == episode_id), None)
    if ep is None or ep.result is None:
        return "-"
    return "yes" if not ep.mismatches else f"no ({len(ep.mismatches)})"


def _group_table(groups: list[GroupSummary], documents: dict[str, list[dict]] | None = None) -> Table:
    """One row per group: counts by outcome, mean time to merge and |jerk|; with the evaluation's own 95%
    intervals (sumo_bridge.metrics, in its JSON) when the group is one evaluate result."""
    extra = sorted({o for g in groups for o in g.outcomes} - set(OUTCOME_ORDER))
    header = ["agent", "episodes", *OUTCOME_ORDER, *extra, "mean time to merge (s)", "mean |jerk| (m/s³)"]
    with_ci = documents is not None
    if with_ci:
        header += ["crash rate [95% CI]", "time to merge [95% CI]", "mean |jerk| [95% CI]"]
    rows = []
    for g in groups:
        row = [g.label, g.episodes, *(f"{g.outcomes.get(o, 0)} ({100 * g.rate(o):.1f}%)" for o in
                                      (*OUTCOME_ORDER, *extra)), mean(g.time_to_merge), mean(g.mean_abs_jerk)]
        if with_ci:
            docs = documents.get(g.label, [])
            row += [_with_ci(docs[0], k, pct) if len(docs) == 1 else "(pooled)" for k, pct in
                    (("crash_rate", True), ("time_to_merge", False), ("mean_abs_jerk", False))]
        rows.append(row)
    return Table(header, rows)


def _with_ci(doc: dict, key: str, percent: bool) -> str:
    v, ci = doc.get(key), doc.get(key + "_ci95")
    if not isinstance(v, (int, float)) or not isinstance(ci, list) or len(ci) != 2:
        return ""
    f = (lambda x: f"{100 * x:.2f}%") if percent else (lambda x: f"{x:.3f}")
    if any(not isinstance(x, (int, float)) or math.isnan(x) for x in (v, *ci)):
        return "-"
    return f"{f(v)} [{f(ci[0])}, {f(ci[1])}]"


# ------------------------------------------------------------------------------------------------- evaluation
def evaluation_report(ev: Evaluation, baseline: str = "st") -> Report:
    labels = list(ev.groups)
    groups = [summarize(label, ev.groups[label]) for label in labels]
    docs = [d for label in labels for d in ev.documents[label]]
    seeds = sorted({r["seed"] for rows in ev.groups.values() for r in rows})
    info = [("results", ", ".join(p.name for p in ev.sources)), ("agents", ", ".join(labels)),
            ("traffic models", ", ".join(sorted({str(d.get("traffic", "")) for d in docs}))),
            ("seeds", f"{seeds[0]}..{seeds[-1]} ({len(seeds)} distinct)"),
            ("code revision", ", ".join(sorted({str(d.get("code_revision", "")) for d in docs})))]
    report = Report(f"Evaluation report: {', '.join(p.name for p in ev.sources)}", info)
    summary = Section("summary", "Summary", "summary")
    summary.blocks.append(_group_table(groups, ev.documents))
    summary.blocks += summary_blocks(groups, {g.label: g.rules for g in groups})
    report.sections.append(summary)

    paired = Section("paired", f"Paired differences against {baseline}", "summary")
    pairs = paired_differences(ev.groups, baseline)
    if not pairs:
        why = (f"no {baseline!r} agent in the results" if baseline not in ev.groups
               else f"no other agent ran on {baseline}'s seeds")
        paired.blocks.append(Note(f"No paired differences: {why} (--baseline names the agent to subtract)."))
    else:
        rows = []
        for p in pairs:
            dj, dt = p.diffs["mean_abs_jerk"], p.diffs["time_to_merge"]
            rows.append([p.agent, p.seeds, mean(dj), f"{sum(d < 0 for d in dj)} / {len(dj)}", mean(dt),
                         f"{sum(d < 0 for d in dt)} / {len(dt)}"])
        paired.blocks.append(Table(["agent", "seeds in common", f"mean Δ {PAIRED_METRICS['mean_abs_jerk']}",
                                    "smoother on", f"mean Δ {PAIRED_METRICS['time_to_merge']}",
                                    "faster on (both merged)"], rows))
        paired.blocks += _figure(figures.paired_figure(pairs, figures.group_colors(labels)), "paired-differences",
                                 f"Per seed, agent minus {baseline}: below zero the agent was smoother (mean |jerk|) "
                                 f"or merged sooner (time to merge, seeds where both merged).")
    report.sections.append(paired)
    return report
