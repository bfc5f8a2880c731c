"""A recording as the report reads it (merge_recorder.mcap_io): per episode the ego's executed motion, the recorded
ST and RL plans, Algorithm 1's decisions and the commands by tick, the recorded EpisodeResult, and the metrics
recomputed from the world states alone (merge_recorder.episode_metrics, as scripts/recording_metrics.py does).

World states stay messages until a figure needs one as a WorldSnapshot (the obstacles' prediction at a chosen
tick): a long recording holds thousands of ticks and the report converts only a few.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from merge_recorder.episode_metrics import OUTCOMES, Recomputed, RecordedSettings, compare, recompute, recorded_settings
from merge_recorder.mcap_io import Decoders, RecordingError, load_recording, message_fields
from merge_world.config import ConfigError
from merge_world.imposed_braking import ImposedBraking
from merge_world.topics import COMMAND_TOPIC, DECISION_TOPIC, RESULT_TOPIC, RL_PLAN_TOPIC, ST_PLAN_TOPIC, WORLD_TOPIC

from .errors import ReportInputError

NO_DECISION = "no decision"   # a tick without a recorded /merge/decision (an agent without the supervisor, a loss)


@dataclass(frozen=True)
class PlanSamples:
    """One recorded SpeedProfile: the motion a planner proposed at a tick."""
    tick: int
    planner: str
    feasible: bool
    t: np.ndarray     # s from the answered tick
    s: np.ndarray     # m, path coordinate along the ego's route


@dataclass
class EpisodeTrace:
    episode_id: int
    dt: float                 # s, tick length
    merge_s: float            # m
    goal_s: float             # m
    ticks: np.ndarray         # the recorded world-state ticks, ascending
    s: np.ndarray             # m, the ego at those ticks
    v: np.ndarray             # m/s
    a: np.ndarray             # m/s^2
    st_plans: dict[int, PlanSamples] = field(default_factory=dict)
    rl_plans: dict[int, PlanSamples] = field(default_factory=dict)
    rules: dict[int, str] = field(default_factory=dict)         # tick -> Algorithm 1's rule
    controllers: dict[int, str] = field(default_factory=dict)   # tick -> "rl" | "st" | "fallback"
    commanded_jerk: dict[int, float] = field(default_factory=dict)   # m/s^3, the first finite command of the tick
    result: dict | None = None        # the recorded EpisodeResult (outcome as a name), None when not recorded
    recomputed: Recomputed | None = None
    mismatches: list[str] = field(default_factory=list)   # recorded result vs recomputed (episode_metrics.compare)
    world: dict[int, object] = field(default_factory=dict, repr=False)   # tick -> WorldState message

    @property
    def time(self) -> np.ndarray:
        """s since the episode's start (tick * dt, as the bridge stamps the world states)."""
        return self.ticks * self.dt

    def applied_jerk(self) -> np.ndarray:
        """m/s^3 over [t_k, t_k+1] for every recorded tick but the last: the ego's acceleration difference, as the
        episode metrics count it (NaN across a tick that was not recorded)."""
        j = np.diff(self.a) / self.dt
        j[np.diff(self.ticks) != 1] = np.nan
        return j

    def snapshot(self, tick: int):
        """The world state of ``tick`` as a validated WorldSnapshot (what the planners plan on)."""
        from merge_world.ros_io import msg_to_snapshot
        try:
            return msg_to_snapshot(self.world[tick])
        except ValueError as exc:
            raise ReportInputError(f"episode {self.episode_id} tick {tick}: unusable world state ({exc})") from exc

    def metrics(self) -> dict:
        """The episode in the per-episode format of evaluate --json (so both inputs share the summary): the recorded
        result, else the recomputed metrics with the rules counted from the decisions."""
        if self.result is not None:
            r = self.result
            rules = dict(zip(r["command_reasons"], r["command_reason_counts"]))
            return {"episode_id": self.episode_id, "seed": r["seed"], "traffic_model": r["traffic_model"],
                    "outcome": r["outcome"], "ticks": r["ticks"], "time_to_merge": r["time_to_merge"],
                    "mean_abs_jerk": r["mean_abs_jerk"], "min_gap": r["min_gap"],
                    "max_highway_brake": r["max_highway_brake"], "fallback_commands": r["fallback_commands"],
                    **{k: r[k] for k in IMPOSED_FIELDS}, "rules": rules}
        c = self.recomputed
        rules: dict[str, int] = {}
        for k in self.ticks.tolist():
            rule = self.rules.get(k, NO_DECISION)
            rules[rule] = rules.get(rule, 0) + 1
        return {"episode_id": self.episode_id, "seed": None, "traffic_model": "", "outcome": c.outcome,
                "ticks": c.ticks, "time_to_merge": c.time_to_merge, "mean_abs_jerk": c.mean_abs_jerk,
                "min_gap": c.min_gap, "max_highway_brake": c.max_highway_brake, "fallback_commands": None,
                **c.imposed.as_dict(), "rules": rules}


IMPOSED_FIELDS = tuple(ImposedBraking().as_dict())   # the figures EpisodeResult carries of imposed braking


@dataclass
class RunRecording:
    path: Path
    run: dict[str, str]               # the recording's "run" metadata (agent, traffic model, seeds, revision, ...)
    settings: RecordedSettings        # the vehicle model, time limit and fallback the run had
    episodes: list[EpisodeTrace]      # episodes with world states, by id
    results_without_states: list[dict] = field(default_factory=list)   # EpisodeResults of unrecorded episodes
    skipped_types: dict[str, str] = field(default_factory=dict)        # schema -> why it could not be decoded

    @property
    def agent(self) -> str:
        return self.run.get("agent", "") or "recorded agent"


def _result_dict(msg) -> dict:
    d = message_fields(msg)
    d["outcome"] = OUTCOMES.get(int(msg.outcome), f"code {msg.outcome}")
    return d


def _plan(msg) -> PlanSamples:
    return PlanSamples(int(msg.tick), str(msg.planner), bool(msg.feasible), np.asarray(msg.t, dtype=float),
                       np.asarray(msg.s, dtype=float))


def load_run(path: str | Path) -> RunRecording:
    """The recording at ``path``, grouped by episode; ReportInputError naming the problem when it cannot be used."""
    path = Path(path)
    try:
        rec = load_recording(path)
    except RecordingError as exc:
        raise ReportInputError(str(exc)) from exc
    dec = Decoders(rec)
    topics = rec.topics()
    counts = rec.counts()
    if not counts.get(WORLD_TOPIC):
        raise ReportInputError(f"{path}: no {WORLD_TOPIC} messages, nothing to report (recorded: "
                               f"{', '.join(f'{t} {n}' for t, n in sorted(counts.items())) or 'no messages'})")
    for topic in (WORLD_TOPIC, RESULT_TOPIC):
        if topic in topics and dec.typed(topics[topic]) is None:   # another definition, or none installed
            raise ReportInputError(f"{path}: cannot read {topic}: {dec.skipped[topics[topic]]}")
    try:
        settings = recorded_settings(rec.metadata)
    except ConfigError as exc:
        raise ReportInputError(f"{path}: {exc}") from exc

    wanted = {WORLD_TOPIC, ST_PLAN_TOPIC, RL_PLAN_TOPIC, DECISION_TOPIC, COMMAND_TOPIC, RESULT_TOPIC}
    by_topic: dict[str, list] = {t: [] for t in wanted}
    for m in rec.messages:
        if m.topic in wanted:
            msg = dec.decode(m)
            if msg is not None:
                by_topic[m.topic].append(msg)

    states: dict[int, dict[int, object]] = {}
    for w in by_topic[WORLD_TOPIC]:
        states.setdefault(int(w.episode_id), {}).setdefault(int(w.tick), w)   # a repeated tick: the first one
    result_msgs = {int(r.episode_id): r for r in by_topic[RESULT_TOPIC]}
    results = {i: _result_dict(r) for i, r in result_msgs.items()}
    episodes = []
    for ep_id in sorted(states):
        world = states[ep_id]
        ticks = np.array(sorted(world), dtype=np.int64)
        first = world[int(ticks[0])]
        ep = EpisodeTrace(episode_id=ep_id, dt=float(first.dt), merge_s=float(first.merge_s),
                          goal_s=float(first.goal_s), ticks=ticks,
                          s=np.array([world[k].ego.s for k in ticks.tolist()]),
                          v=np.array([world[k].ego.speed for k in ticks.tolist()]),
                          a=np.array([world[k].ego.accel for k in ticks.tolist()]),
                          result=results.get(ep_id), world=world)
        if not (ep.dt > 0 and math.isfinite(ep.dt)):
            raise ReportInputError(f"{path}: episode {ep_id}: world states with tick length {ep.dt!r}")
        episodes.append(ep)
    by_id = {e.episode_id: e for e in episodes}
    for topic, into in ((ST_PLAN_TOPIC, "st_plans"), (RL_PLAN_TOPIC, "rl_plans")):
        for p in by_topic[topic]:
            ep = by_id.get(int(p.episode_id))
            if ep is not None and len(p.t) == len(p.s) and len(p.t) > 0:
                getattr(ep, into).setdefault(int(p.tick), _plan(p))
    for d in by_topic[DECISION_TOPIC]:
        ep = by_id.get(int(d.episode_id))
        if ep is not None and int(d.tick) not in ep.rules:
            ep.rules[int(d.tick)] = str(d.rule)
            ep.controllers[int(d.tick)] = str(d.controller)
    commands_by_ep: dict[int, list] = {}
    for c in by_topic[COMMAND_TOPIC]:
        commands_by_ep.setdefault(int(c.episode_id), []).append(c)
        ep = by_id.get(int(c.episode_id))
        if ep is not None and math.isfinite(c.jerk):
            ep.commanded_jerk.setdefault(int(c.tick), float(c.jerk))
    for ep in episodes:
        ep.recomputed = recompute(list(ep.world.values()), commands_by_ep.get(ep.episode_id, []),
                                  settings.vehicle.limits, settings.time_limit, settings.fallback,
                                  settings.fallback_decel, settings.imposed_braking)
        if ep.episode_id in result_msgs:
            ep.mismatches = compare(result_msgs[ep.episode_id], ep.recomputed)
    return RunRecording(path=path, run=dict(rec.metadata.get("run", {})), settings=settings, episodes=episodes,
                        results_without_states=[r for i, r in sorted(results.items()) if i not in by_id],
                        skipped_types=dict(dec.skipped))
