"""Fault injection over the full graph: each standard fault, run as one lockstep episode through merge_run,
with what must happen checked.

    source scripts/env.sh
    python scripts/faults.py                      # every scenario, a table of pass/fail
    python scripts/faults.py policy_lost st_lost  # some of them
    python scripts/faults.py --list

Scenarios (heavy traffic, seed 3, the combined agent with the shipped weights, short deadlines so a fault costs
little wall time: supervisor input_deadline 0.15 s, bridge command_deadline 0.4 s):
  policy_lost      kill -9 ddpg_policy at tick 20: the supervisor goes on with ST (rl_missing), nothing crashes
  st_lost          kill -9 st_planner at 20, restart at 45: safe braking meanwhile (st_missing), the episode is
                   marked degraded, the restarted planner rejoins (ST/RL decisions after it)
  supervisor_lost  kill -9 the supervisor at 20, restart at 40: the bridge's deadline fallback meanwhile, counted;
                   the restarted supervisor rejoins
  recorder_lost    kill -9 the recorder at 60 (flush_period 0.2 s): the graph goes on, the run ends with exit code
                   3 (recording lost); merge_repair_mcap recovers the file up to that point (the episode's
                   first ticks, in order)
  rl_plan_drop     30% of the RL plans dropped: those ticks go to ST (rl_missing), no bridge fallback
  world_delay      the ST planner's world states delayed 50 ms (deadlines 3-5 s for this case and its baseline):
                   no fallback, the same episode as without the delay
Exit code 0 when every scenario passed.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

BASE = ["--traffic", "heavy", "--episodes", "1", "--seed", "3", "--agent", "combined", "--timeout", "200",
        "--deadline", "0.4", "--param", "supervisor:input_deadline:=0.15"]


def expect(cond: bool, what: str, failures: list[str]) -> None:
    if not cond:
        failures.append(what)


def finished(run: dict, failures: list[str], rc: int = 0) -> dict:
    expect(run["rc"] == rc and len(run["episodes"]) == 1, f"run did not finish one episode (rc {run['rc']})",
           failures)
    ep = run["episodes"][0] if run["episodes"] else {"rules": {}, "outcome": "none"}
    # every tick is accounted for: a command applied for its rule, or the bridge's fallback
    counted = sum(ep["rules"].values()) + ep.get("fallback_commands", 0)
    expect(not run["episodes"] or counted == ep["ticks"],
           f"{counted} ticks accounted for (rules + bridge fallbacks) of {ep.get('ticks')}", failures)
    return ep


def check_policy_lost(run: dict) -> list[str]:
    f: list[str] = []
    ep = finished(run, f)
    expect(ep["outcome"] != "crashed", "crashed", f)
    expect(ep["rules"].get("rl_missing", 0) > 0, "no rl_missing decision after the policy died", f)
    expect(ep.get("fallback_commands") == 0, "bridge fallbacks although the supervisor answered", f)
    return f


def check_st_lost(run: dict) -> list[str]:
    f: list[str] = []
    ep = finished(run, f)
    expect(ep["outcome"] != "crashed", "crashed", f)
    expect(ep["rules"].get("st_missing", 0) > 0, "no st_missing (braking) decision while the planner was down", f)
    expect(ep.get("degraded") is True and ep.get("degraded_commands", 0) > 0, "episode not marked degraded", f)
    rejoined = sum(n for r, n in ep["rules"].items() if r not in ("st_missing", "rl_missing"))
    expect(rejoined > 0 and ep["ticks"] > 45, "no ST/RL decision after the planner restarted", f)
    return f


def check_supervisor_lost(run: dict) -> list[str]:
    f: list[str] = []
    ep = finished(run, f)
    expect(ep["outcome"] != "crashed", "crashed", f)
    expect(ep.get("fallback_commands", 0) > 0 and ep.get("degraded") is True,
           "no bridge deadline fallback while the supervisor was down", f)
    expect(sum(ep["rules"].values()) > 20, "the restarted supervisor did not rejoin (no decisions after it)", f)
    return f


def check_recorder_lost(run: dict) -> list[str]:
    f: list[str] = []
    ep = finished(run, f, rc=3)   # the episode finished; the run says the recording was lost
    expect("recording lost:" in run["log"], "the lost recording was not reported", f)
    expect(ep["outcome"] != "crashed" and ep.get("fallback_commands") == 0, "the graph did not go on cleanly", f)
    # kill -9 loses at most the last flush_period (0.2 s here) of messages: the rest is a readable prefix
    rec = Path(run["recording"])
    fixed = rec.with_suffix(".repaired.mcap")
    out = subprocess.run([sys.executable, "-m", "merge_recorder.repair", str(rec), str(fixed)],
                         capture_output=True, text=True, timeout=60)
    expect(out.returncode == 0 and fixed.is_file(), f"repair failed: {out.stdout}{out.stderr}", f)
    if fixed.is_file():
        from merge_recorder.mcap_io import iter_decoded, load_recording
        ticks = [m.tick for _, m in iter_decoded(load_recording(fixed), ["/merge/world_state"])]
        expect(len(ticks) > 0 and ticks == list(range(len(ticks))),
               f"the recovered world states are not the episode's first ticks: {ticks[:5]}..{ticks[-5:]}", f)
        run["recovered_world_states"] = len(ticks)
    return f


def check_rl_plan_drop(run: dict) -> list[str]:
    f: list[str] = []
    ep = finished(run, f)
    expect(ep["outcome"] != "crashed", "crashed", f)
    share = ep["rules"].get("rl_missing", 0) / max(1, ep["ticks"])
    expect(0.1 < share < 0.5, f"rl_missing on {share:.0%} of ticks, expected about 30%", f)
    expect(ep.get("fallback_commands") == 0, "bridge fallbacks", f)
    return f


def check_world_delay(run: dict) -> list[str]:
    f: list[str] = []
    ep = finished(run, f)
    base = run_graph(GENEROUS, "world_delay_baseline")
    b = base["episodes"][0] if base["episodes"] else {}
    expect(ep.get("fallback_commands") == 0, "fallbacks under a 50 ms delay", f)
    same = ("outcome", "ticks", "mean_abs_jerk", "rules")
    expect(all(ep.get(k) == b.get(k) for k in same),
           "a different episode than without the delay: "
           f"delayed {[ep.get(k) for k in same]} vs baseline {[b.get(k) for k in same]}\nbaseline log: {base['log']}", f)
    return f


# deadlines far above the 50 ms delay plus planning time on a loaded machine, for the run and its baseline alike
# (3 s: a one-off stall of a process on a loaded 2-core machine, seen at 1 s in CI, must not fail the comparison)
GENEROUS = ["--deadline", "5.0", "--param", "supervisor:input_deadline:=3.0"]
SCENARIOS = {
    "policy_lost": (["--fault", "kill:ddpg_policy@20"], check_policy_lost),
    "st_lost": (["--fault", "kill:st_planner@20", "--fault", "restart:st_planner@45"], check_st_lost),
    "supervisor_lost": (["--fault", "kill:supervisor@20", "--fault", "restart:supervisor@40"], check_supervisor_lost),
    "recorder_lost": (["--fault", "kill:recorder@60", "--record-in", "process", "--param",
                       "recorder:flush_period:=0.2"], check_recorder_lost),
    "rl_plan_drop": (["--relay", "ddpg_policy:out:/merge/rl_plan:drop=0.3,seed=1"], check_rl_plan_drop),
    "world_delay": (["--relay", "st_planner:in:/merge/world_state:delay=0.05", *GENEROUS], check_world_delay),
}


def run_graph(extra: list[str], name: str, workdir: Path | None = None) -> dict:
    workdir = workdir or Path(tempfile.mkdtemp(prefix=f"fault-{name}-"))
    out, rec = workdir / "run.json", workdir / "run.mcap"
    record = ["--record", str(rec)] if name == "recorder_lost" else ["--no-record"]
    proc = subprocess.run([sys.executable, "-m", "merge_launch.run", *BASE, *record, *extra,
                           "--json", str(out)], capture_output=True, text=True, timeout=300)
    run = json.loads(out.read_text()) if out.is_file() else {"episodes": []}
    run.update(rc=proc.returncode, log=proc.stdout[-2000:] + proc.stderr[-2000:], recording=str(rec))
    return run


def run_scenario(name: str, workdir: Path | None = None) -> tuple[dict, list[str]]:
    extra, check = SCENARIOS[name]
    run = run_graph(extra, name, workdir)
    return run, check(run)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenarios", nargs="*", help=f"default: all ({', '.join(SCENARIOS)})")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--json", type=Path, help="write every scenario's run and verdict here")
    a = ap.parse_args(argv)
    if a.list:
        print("\n".join(SCENARIOS))
        return 0
    unknown = [s for s in a.scenarios if s not in SCENARIOS]
    if unknown:
        ap.error(f"unknown scenario(s) {', '.join(unknown)}; known: {', '.join(SCENARIOS)}")
    report, ok = {}, True
    for name in a.scenarios or SCENARIOS:
        run, failures = run_scenario(name)
        ep = run["episodes"][0] if run["episodes"] else {}
        ok &= not failures
        print(f"{name:16s} {'PASS' if not failures else 'FAIL':4s}  outcome {ep.get('outcome', '-'):9s} "
              f"ticks {ep.get('ticks', '-')!s:>4s}  bridge fallbacks {ep.get('fallback_commands', '-')!s:>3s}  "
              f"degraded {ep.get('degraded', '-')!s:5s}  rules {ep.get('rules', {})}"
              + "".join(f"\n    - {x}" for x in failures), flush=True)
        if failures:
            print(run["log"], file=sys.stderr)
        report[name] = {"failures": failures, **{k: v for k, v in run.items() if k != "log"}}
    if a.json:
        a.json.write_text(json.dumps(report, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
