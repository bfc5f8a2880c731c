"""Recompute every episode's outcome and metrics from a recording's world states and compare them with the recorded
/merge/episode_result messages.

    source scripts/env.sh && python scripts/recording_metrics.py RECORDING.mcap [--json OUT] [--gap-tol 0.05]

How the unseen last step of an episode is reconstructed (the bridge publishes the result instead of the last
state) is described in src/merge_recorder/merge_recorder/episode_metrics.py. Prints one row per episode
(recorded / recomputed) and the mismatches. Exit code: 0 all recorded results agree within tolerance; 1 a mismatch,
an episode result without world states, or (unless --allow-incomplete) an episode with unrecorded ticks;
2 the recording cannot be read (truncated or corrupt: the message says how much is readable and how to repair it).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

WORLD, RESULT, COMMAND = "/merge/world_state", "/merge/episode_result", "/merge/jerk_command"


def fmt(x: float, spec: str = ".3f") -> str:
    x = float(x)
    return "-" if math.isnan(x) else ("inf" if math.isinf(x) else format(x, spec))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("recording", type=Path)
    ap.add_argument("--json", type=Path, help="write the recomputed metrics and the comparison here")
    ap.add_argument("--time-tol", type=float, default=1e-6, help="s (time to merge)")
    ap.add_argument("--jerk-tol", type=float, default=1e-6, help="m/s^3 (mean |jerk|)")
    ap.add_argument("--gap-tol", type=float, default=0.05, help="m (closest gap; the last tick is predicted)")
    ap.add_argument("--allow-incomplete", action="store_true",
                    help="episodes with unrecorded ticks are reported but do not fail the check")
    a = ap.parse_args(argv)

    from merge_recorder.episode_metrics import OUTCOMES, Tolerances, compare, recompute, recorded_settings
    from merge_recorder.mcap_io import Decoders, RecordingError, load_recording
    from merge_world.config import ConfigError

    try:
        rec = load_recording(a.recording)
    except RecordingError as exc:
        print(f"recording_metrics: {exc}", file=sys.stderr)
        return 2
    dec = Decoders(rec)
    topics = rec.topics()
    skipped = sorted(f"{t} ({s})" for t, s in topics.items() if t in (WORLD, RESULT, COMMAND) and dec.typed(s) is None)
    if WORLD not in topics:
        print(f"recording_metrics: {a.recording} has no {WORLD} messages (topics: {', '.join(sorted(topics))})",
              file=sys.stderr)
        return 2
    unusable = {t: dec.skipped[topics[t]] for t in (WORLD, RESULT) if t in topics and dec.typed(topics[t]) is None}
    if unusable:   # another definition of the type, or none installed: the messages cannot be read as recorded
        print(f"recording_metrics: {a.recording}: cannot read " + "; ".join(f"{t}: {why}" for t, why in unusable.items()),
              file=sys.stderr)
        return 2
    states, results, commands = [], [], []
    for m in rec.messages:
        if m.topic in (WORLD, RESULT, COMMAND):
            msg = dec.decode(m)
            if msg is not None:
                {WORLD: states, RESULT: results, COMMAND: commands}[m.topic].append(msg)
    if dec.skipped:
        print("skipped (unknown message types): " + "; ".join(f"{k}: {v}" for k, v in dec.skipped.items()))
    try:
        settings = recorded_settings(rec.metadata)
    except ConfigError as exc:
        print(f"recording_metrics: {exc}", file=sys.stderr)
        return 2
    limits, time_limit = settings.vehicle.limits, settings.time_limit
    fallback, decel = settings.fallback, settings.fallback_decel
    tol = Tolerances(time=a.time_tol, jerk=a.jerk_tol, gap=a.gap_tol)

    by_ep: dict[int, list] = {}
    for s in states:
        by_ep.setdefault(int(s.episode_id), []).append(s)
    res_by_ep = {int(r.episode_id): r for r in results}
    rows, failures, report = [], 0, []
    print(f"{'ep':>4} {'seed':>6} {'traffic':8} {'outcome rec/new':21} {'ticks':>9} {'merge s':>15} "
          f"{'mean|jerk|':>15} {'closest gap m':>15}  status")
    for ep in sorted(set(by_ep) | set(res_by_ep)):
        res = res_by_ep.get(ep)
        if ep not in by_ep:
            failures += 1
            print(f"{ep:4d} {res.seed:6d} {res.traffic_model:8} {'(no world states recorded)':60}  FAIL")
            report.append({"episode_id": ep, "status": "no_states"})
            continue
        r = recompute(by_ep[ep], commands, limits, time_limit, fallback, decel, settings.imposed_braking)
        if res is None:
            status, problems = "NO RESULT (abandoned or recording stopped)", []
        else:
            problems = compare(res, r, tol)
            status = "ok" if not problems else "MISMATCH"
            if not r.complete:
                status = ("INCOMPLETE" if not problems else "MISMATCH, INCOMPLETE")
                if not a.allow_incomplete:
                    failures += 1
                elif problems:
                    failures += 1
            elif problems:
                failures += 1
        rec_out = OUTCOMES.get(int(res.outcome), "?") if res else "-"
        print(f"{ep:4d} {res.seed if res else -1:6d} {res.traffic_model if res else '':8} "
              f"{rec_out + '/' + r.outcome:21} {(str(res.ticks) if res else '-') + '/' + str(r.ticks):>9} "
              f"{(fmt(res.time_to_merge, '.1f') if res else '-') + '/' + fmt(r.time_to_merge, '.1f'):>15} "
              f"{(fmt(res.mean_abs_jerk) if res else '-') + '/' + fmt(r.mean_abs_jerk):>15} "
              f"{(fmt(res.min_gap, '.2f') if res else '-') + '/' + fmt(r.min_gap, '.2f'):>15}  {status}")
        for p in problems:
            print(f"       {p}")
        for n in r.notes:
            print(f"       note: {n}")
        report.append({"episode_id": ep, "status": status, "problems": problems, "notes": r.notes,
                       "final_jerk_source": r.final_jerk_source,
                       "recomputed": {**{k: getattr(r, k) for k in ("outcome", "ticks", "time_to_merge",
                                                                     "mean_abs_jerk", "min_gap", "max_highway_brake",
                                                                     "initial_speed")}, **r.imposed.as_dict()}})
    compared = sum(1 for e in report if e.get("problems") is not None and e["status"] != "no_states"
                   and not e["status"].startswith("NO RESULT"))
    print(f"{compared} episode result(s) compared, {failures} failing"
          + (f"; skipped topics: {', '.join(skipped)}" if skipped else ""))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"recording": str(a.recording), "episodes": report}, indent=2, default=str))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
