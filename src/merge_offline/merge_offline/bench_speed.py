"""Where a tick's time goes, and how fast the agents run against an earlier revision, in one run.

    merge_bench_speed [--baseline CHECKOUT] [--graph] [--hogs 2 --hog-episodes 100] [--json runs/speed.json]

- Stages, in-process: the combined and ST agents' ticks split into the simulation (SUMO's step, the snapshot,
  the rest), Algorithm 1's rollout (f-hat and the safety checks, the policy), the two ST plans (f-hat's prediction,
  the DP kernel, the QP, the rest) and the terminal check, in ms a tick; and the floor beside it: the simulation
  step alone and one ST plan, the parts no glue code can remove.
- --baseline CHECKOUT (repeatable): a built checkout of another revision (scripts/setup.sh run in it). Episodes/s
  of the ST and combined agents, measured in each checkout's environment and this one's in every one of ``--rounds``
  rounds (the order rotated) on the same seeds and weights; each baseline's ratio of the medians is printed (this
  machine's speed drifts between minutes, so only ratios measured side by side mean anything).
- --graph: the node graph's tick round trip (median, p99, max: the periods between the /clock messages of an
  episode; the episodes' starts, where the simulation resets, apart) and its hops, from an observer's arrival
  times (world state -> ST plan / RL plan -> command -> next tick); --hogs N starts N busy processes beside a
  graph run of --hog-episodes episodes and reports the bridge's fallbacks and the p99.
- --variant "NAME:=VALUE ..." (repeatable): this checkout with those st_planner parameters in place of the installed
  ones (qp_polish:=false, ds:=0.1), measured in the same rounds as the checkouts, its ratios against this revision as
  installed and against each baseline. A variant plans differently: it prices a deliberate plan change
  (docs/qp_tradeoff.md has the episodes' side of one), it is not a revision's speed-up.

Seeds: the validation range (merge_world.seeds), heavy traffic, the shipped heavy policy.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from merge_launch.processes import apply_priority, die_with_launcher, priority_arg, priority_refused
from merge_world.config import ConfigError, parse_assignments
from merge_world.seeds import VALIDATION

FIRST_SEED = VALIDATION.start + 2000


def pct(x) -> dict:
    x = np.asarray(x, dtype=float) * 1e3
    return {"median_ms": float(np.median(x)), "p99_ms": float(np.percentile(x, 99)), "max_ms": float(x.max()),
            "n": int(x.size)}


# ------------------------------------------------------------------------------------------- stages, in-process
class StageTimer:
    """Wall time per named stage, by wrapping callables on objects and modules (instance or module attributes; the
    classes are untouched). Nested stages are timed inclusively; ``report`` subtracts what it is told to."""

    def __init__(self):
        self.seconds = collections.defaultdict(float)
        self.calls = collections.defaultdict(int)

    def wrap(self, owner, attr: str, stage: str) -> None:
        inner = getattr(owner, attr)
        seconds, calls, clock = self.seconds, self.calls, time.perf_counter

        def timed(*args, **kwargs):
            t = clock()
            try:
                return inner(*args, **kwargs)
            finally:
                seconds[stage] += clock() - t
                calls[stage] += 1
        setattr(owner, attr, timed)


def _instrumented(agent_name: str, model_dir):
    """A simulation and an agent with every stage wrapped in one StageTimer."""
    import libsumo
    import merge_supervisor.algorithm1 as algorithm1
    import st_planner.lattice as lattice_module
    from merge_offline.agents import make_agent
    from sumo_bridge.simulation import MergeSimulation
    sim = MergeSimulation()
    agent = make_agent(agent_name, model_dir=model_dir)
    timer = StageTimer()
    timer.wrap(sim, "step", "simulation")
    timer.wrap(sim, "_snapshot", "simulation: snapshot")
    timer.wrap(libsumo, "simulationStep", "simulation: SUMO step")
    planner = agent.planner
    timer.wrap(planner, "plan", "ST plan")
    timer.wrap(planner, "_predict", "ST plan: f-hat prediction")
    timer.wrap(planner.lattice, "solve", "ST plan: DP")
    timer.wrap(lattice_module, "_dp_kernel", "kernel: DP")
    timer.wrap(planner.qp, "solve", "ST plan: QP")
    solve, ext = planner.qp.solve, planner.qp.solver._solver

    def qp_solve(*args):   # OSQP's own clock: the ADMM iterations and the polish, no Python around them
        r = solve(*args)
        timer.seconds["kernel: OSQP"] += ext.info.solve_time + ext.info.polish_time
        return r
    planner.qp.solve = qp_solve
    if agent_name == "combined":
        timer.wrap(agent, "act", "Algorithm 1")
        timer.wrap(algorithm1, "rollout_world", "Algorithm 1: rollout")
        timer.wrap(agent.policy, "_forward", "kernel: policy MLP")   # the TorchPolicy's own
        timer.wrap(agent, "policy", "Algorithm 1: rollout: policy")
        timer.wrap(algorithm1, "terminal_check", "Algorithm 1: terminal check")
    return sim, agent, timer


def stage_table(timer: StageTimer, ticks: int, wall: float) -> dict:
    """ms a tick per stage, each parent's own time ('rest') apart."""
    ms = {k: v / ticks * 1e3 for k, v in timer.seconds.items()}
    out = {"tick_ms": wall / ticks * 1e3, "ticks": ticks, "stages_ms": {}}
    st = out["stages_ms"]
    st["simulation: SUMO step"] = ms.get("simulation: SUMO step", 0.0)
    st["simulation: snapshot"] = ms.get("simulation: snapshot", 0.0)
    st["simulation: rest"] = ms["simulation"] - st["simulation: SUMO step"] - st["simulation: snapshot"]
    for k in ("f-hat prediction", "DP", "QP"):
        st[f"ST plan: {k}"] = ms.get(f"ST plan: {k}", 0.0)
    st["ST plan: rest"] = ms["ST plan"] - sum(st[f"ST plan: {k}"] for k in ("f-hat prediction", "DP", "QP"))
    if "Algorithm 1" in ms:
        st["Algorithm 1: rollout: policy"] = ms["Algorithm 1: rollout: policy"]
        st["Algorithm 1: rollout: f-hat, checks"] = ms["Algorithm 1: rollout"] - ms["Algorithm 1: rollout: policy"]
        st["Algorithm 1: terminal check"] = ms["Algorithm 1: terminal check"]
        st["Algorithm 1: rest"] = (ms["Algorithm 1"] - ms["Algorithm 1: rollout"] - ms["ST plan"]
                                   - ms["Algorithm 1: terminal check"])
    st["episode loop: rest"] = out["tick_ms"] - ms["simulation"] - ms.get("Algorithm 1", ms["ST plan"])
    out["plans_per_tick"] = timer.calls["ST plan"] / ticks
    # the compiled kernels inside those stages: SUMO's step, the DP, OSQP, the policy's three matrix products
    out["kernels_ms"] = kernels = {"SUMO step": st["simulation: SUMO step"], "DP": ms.get("kernel: DP", 0.0),
                                   "OSQP": ms.get("kernel: OSQP", 0.0),
                                   "policy MLP": ms.get("kernel: policy MLP", 0.0)}
    out["kernels_share"] = sum(kernels.values()) / out["tick_ms"]
    return out


def bench_stages(model_dir, episodes: int) -> dict:
    from sumo_bridge.episodes import run_episode
    out = {}
    for name in ("combined", "st"):
        sim, agent, timer = _instrumented(name, model_dir)
        run_episode(sim, agent, "heavy", FIRST_SEED - 1)     # warm-up, untimed
        timer.seconds.clear()
        timer.calls.clear()
        traces = [[] for _ in range(episodes)]
        t = time.perf_counter()
        ticks = sum(run_episode(sim, agent, "heavy", FIRST_SEED + i, trace=traces[i])["ticks"]
                    for i in range(episodes))
        out[name] = stage_table(timer, ticks, time.perf_counter() - t)
        sim.close()
        if name == "combined":
            out["floor"] = bench_floor(model_dir, traces)
    return out


def bench_floor(model_dir, traces) -> dict:
    """What no glue code can remove, on the combined agent's own episodes: the simulation alone (its commands
    replayed: the same episodes, no agent), one ST plan and one policy call on each snapshot it saw."""
    from ddpg_policy.artefact import load_policy
    from st_planner.planner import STPlanner
    from sumo_bridge.episodes import PolicyAgent, run_episode
    from sumo_bridge.simulation import MergeSimulation
    from merge_offline.agents import default_st_config
    sim = MergeSimulation()
    snaps: list = []
    ticks, wall = 0, 0.0
    for i, trace in enumerate(traces):
        commands = iter([j for _, j in trace])
        t = time.perf_counter()
        ticks += run_episode(sim, PolicyAgent(lambda x: snaps.append(x) or next(commands), "replay"), "heavy",
                             FIRST_SEED + i)["ticks"]
        wall += time.perf_counter() - t
    sim.close()
    planner = STPlanner(default_st_config())
    policy = load_policy(model_dir)
    plan_t, policy_t = [], []
    for x in snaps:
        t = time.perf_counter()
        planner.plan(x)
        plan_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        policy(x)
        policy_t.append(time.perf_counter() - t)
    return {"simulation_tick_ms": wall / ticks * 1e3, "st_plan": pct(plan_t), "policy": pct(policy_t),
            "ticks": ticks}


# ------------------------------------------------------------------------------------------- side by side
_EPISODES_PER_S = """
import json, sys, time
from pathlib import Path
try:
    from merge_offline.agents import make_agent
except ImportError:   # a revision before 2026-12-17 (fbcb6cf), whose agents lived in merge_supervisor
    from merge_supervisor.agents import make_agent
from sumo_bridge.episodes import run_episode
from sumo_bridge.simulation import MergeSimulation
agents, n, first, model = sys.argv[1].split(","), int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4])
options, overrides, out = {}, {}, {}
if len(sys.argv) > 5:   # a variant: st_planner parameters in place of the installed ones
    from merge_offline.agents import default_st_config
    overrides = json.loads(sys.argv[5])
    options["st_config"] = default_st_config(overrides)
sim = MergeSimulation()
for name in agents:
    agent = make_agent(name, model_dir=model, **options)
    run_episode(sim, agent, "heavy", first - 1)
    t = time.perf_counter()
    ticks = sum(run_episode(sim, agent, "heavy", first + i)["ticks"] for i in range(n))
    out[name] = {"episodes_per_s": n / (time.perf_counter() - t), "ticks": ticks,
                 "planner_parameters": {k: getattr(agent.planner.cfg, k) for k in overrides}}
print("RESULT " + json.dumps(out))
"""


def planner_variant(text: str) -> tuple[str, dict]:
    """--variant's value, "NAME:=VALUE ..." (st_planner parameters, the values YAML as in merge_run --param) ->
    (its label, the overrides as the planner reads them); a malformed item, an unknown key, a bad value or a value
    the installed planner already has raises ConfigError naming it."""
    from .agents import default_st_config
    overrides = parse_assignments(text.split(), "--variant")
    if not overrides:
        raise ConfigError("--variant: no NAME:=VALUE given")
    config, installed = default_st_config(overrides), default_st_config()   # the planner config's own checks
    overrides = {k: getattr(config, k) for k in overrides}   # as the planner reads them (YAML's 1 for 1.0)
    same = [k for k, v in overrides.items() if getattr(installed, k) == v]
    if same:
        raise ConfigError(f"--variant: {', '.join(same)}: the installed planner's value already (a variant of "
                          "nothing)")
    return " ".join(f"{k}:={json.dumps(v)}" for k, v in overrides.items()), overrides


def episodes_per_s_in(checkout: Path, agents, episodes: int, model_dir, overrides: dict | None = None) -> dict:
    """Episodes/s of ``agents`` measured in a fresh process in ``checkout``'s environment (its scripts/env.sh), with
    ``overrides`` in place of the installed st_planner parameters (this checkout's variants only)."""
    variant = "" if overrides is None else " " + shlex.quote(json.dumps(overrides))
    cmd = (f"source {shlex.quote(str(checkout / 'scripts' / 'env.sh'))} && exec python -c \"$MERGE_BENCH_CODE\" "
           f"{','.join(agents)} {episodes} {FIRST_SEED} {shlex.quote(str(model_dir))}{variant}")
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("AMENT_", "COLCON_", "PYTHONPATH", "VIRTUAL_ENV", "MERGE_CACHE_DIR"))}
    env["MERGE_BENCH_CODE"] = _EPISODES_PER_S
    if not (checkout / ".venv").is_dir():   # a worktree set up with MERGE_VENV: this venv (the same wheels)
        env["MERGE_VENV"] = sys.prefix
    env["PATH"] = ":".join(p for p in env.get("PATH", "").split(":") if "/install/" not in p and ".venv" not in p)
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env, cwd=checkout)
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")), None)
    if r.returncode != 0 or line is None:
        raise SystemExit(f"merge_bench_speed: the episodes run in {checkout} failed (exit {r.returncode}):\n"
                         + (r.stderr or r.stdout)[-2000:])
    res = json.loads(line[len("RESULT "):])
    for agent in agents:   # what each agent's planner ran with (a baseline's revision reports nothing)
        ran = res[agent].pop("planner_parameters", {})
        if overrides is not None and ran != overrides:
            raise SystemExit(f"merge_bench_speed: the {agent} agent's planner in {checkout} ran with {ran}, not the "
                             f"variant's {overrides}")
    return res


def bench_side_by_side(baselines: list[Path], here: Path, episodes: int, rounds: int, model_dir,
                       variants: list[tuple[str, dict]] = ()) -> dict:
    """Episodes/s of the ST and combined agents in each baseline checkout, in this one and in this one with each
    variant's planner parameters, all measured in every round, the order rotated from round to round; each
    baseline's ratios to this revision, and this revision's with each variant, median and per round."""
    agents = ("st", "combined")
    measured = [*((tree, None) for tree in baselines), (here, None), *((here, ov) for _, ov in variants)]
    runs: list[dict[str, list[float]]] = [{a: [] for a in agents} for _ in measured]
    for r in range(rounds):
        for t in [*range(r % len(measured), len(measured)), *range(r % len(measured))]:
            tree, overrides = measured[t]
            res = episodes_per_s_in(tree, agents, episodes, model_dir, overrides)
            for a in agents:
                runs[t][a].append(res[a]["episodes_per_s"])
    this = runs[len(baselines)]

    def ratios(reference: dict, candidate: dict, reference_key: str) -> dict:
        out = {}
        for a in agents:
            old, new = float(np.median(reference[a])), float(np.median(candidate[a]))
            out[a] = {reference_key: old, "episodes_per_s": new, "ratio": new / old,
                      "ratio_per_round": [n / o for n, o in zip(candidate[a], reference[a])]}
        return out
    revisions = [_revision(tree) for tree in baselines]
    out = {"rounds": rounds, "episodes": episodes, "this": this, "baselines": [], "variants": []}
    for rev, base in zip(revisions, runs):
        out["baselines"].append({"baseline_revision": rev, "runs": base,
                                 **ratios(base, this, "baseline_episodes_per_s")})
    for (label, overrides), var in zip(variants, runs[len(baselines) + 1:]):
        out["variants"].append({
            "variant": label, "overrides": overrides, "runs": var, **ratios(this, var, "installed_episodes_per_s"),
            "against_baselines": [{"baseline_revision": rev, **ratios(base, var, "baseline_episodes_per_s")}
                                  for rev, base in zip(revisions, runs)]})
    return out


def _revision(tree: Path) -> str:
    r = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    return r.stdout.strip() + ("+dirty" if dirty else "")


# ------------------------------------------------------------------------------------------- the graph
HOPS = ("world state -> RL plan", "world state -> ST plan", "last plan -> command", "command -> next tick")


def graph_run(model_dir, episodes: int, hops: bool, hogs: int = 0, priority: str = "normal") -> dict:
    """One merge_run of the combined graph watched by an observer: /clock periods (the tick round trip) and, with
    ``hops``, the arrival of each tick's messages. ``hogs`` busy processes run beside it; the loop's nodes run at
    ``priority`` (merge_run --loop-priority)."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from merge_interfaces.msg import EpisodeResult, JerkCommand, SpeedProfile, WorldState
    from merge_world import topics
    from merge_world.ros_io import claim_domain_id
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID") or str(claim_domain_id()))
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    # with a real-time loop the observer (its DDS threads too, started by rclpy.init) is real-time as well, so that
    # the times it takes are the graph's, not its own wait for a CPU; the hogs and the launcher run as in a real run
    own = os.sched_getscheduler(0), os.sched_getparam(0)

    def as_before() -> None:
        die_with_launcher()
        os.sched_setscheduler(0, *own)
    if priority.startswith("fifo:"):
        apply_priority(priority)
    hog_procs = []
    clock: list[tuple[int, float]] = []   # (the /clock value in ns, its arrival)
    ended: list[int] = []                  # each EpisodeResult's stamp (ns): where an episode ended
    seen: dict[tuple[str, int], float] = {}
    rclpy.init(args=[])
    node = None
    try:
        node = rclpy.create_node("bench_speed_observer")
        node.create_subscription(Clock, topics.CLOCK_TOPIC,
                                 lambda m: clock.append((m.clock.sec * 10 ** 9 + m.clock.nanosec, time.perf_counter())),
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        node.create_subscription(EpisodeResult, topics.RESULT_TOPIC,
                                 lambda m: ended.append(m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec),
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        if hops:
            best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
            for key, typ, topic in (("ws", WorldState, topics.WORLD_TOPIC), ("st", SpeedProfile, topics.ST_PLAN_TOPIC),
                                    ("rl", SpeedProfile, topics.RL_PLAN_TOPIC),
                                    ("cmd", JerkCommand, topics.COMMAND_TOPIC)):
                def arrived(msg, key=key):
                    stamp = msg.header.stamp
                    seen.setdefault((key, stamp.sec * 10 ** 9 + stamp.nanosec), time.perf_counter())
                node.create_subscription(typ, topic, arrived, best_effort)
        hog_procs += [subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=as_before)
                      for _ in range(hogs)]
        proc = subprocess.Popen([sys.executable, "-m", "merge_launch.run", "--agent", "combined", "--episodes",
                                 str(episodes), "--seed", str(FIRST_SEED), "--traffic", "heavy", "--no-record",
                                 "--loop-priority", priority, "--param", f"ddpg_policy:model_dir:={model_dir}"], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=as_before)
        while proc.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.05)
        log = proc.stdout.read()
    finally:
        for h in hog_procs:
            h.kill()
            h.wait()
        if node is not None:   # its DDS participant, readers of the graph's topics, gone before the next run's graph
            node.destroy_node()
        rclpy.try_shutdown()
        os.sched_setscheduler(0, *own)
    if proc.returncode != 0:
        raise SystemExit(f"merge_bench_speed: the graph run failed (exit {proc.returncode}):\n{log[-2000:]}")
    summary = [ln.strip() for ln in log.splitlines() if "fallback / rejected" in ln]
    ticks, starts, left_out = split_clock_periods(clock, ended)
    out = {"episodes": episodes, "hogs": hogs, "loop_priority": priority, "tick_round_trip": pct(ticks),
           "episode_starts": pct(starts) if starts else None, "every_clock_period": pct(np.diff([a for _, a in clock])),
           "clock_periods_left_out": left_out,
           "graph_summary": summary[-1] if summary else "", "fallbacks": _fallbacks(summary[-1] if summary else "")}
    if hops:
        out["hops"] = _hops(seen, clock)
    return out


def split_clock_periods(clock: list[tuple[int, float]], ended: list[int]) -> tuple[list[float], list[float], int]:
    """The periods (s) between consecutive /clock messages, given as (clock value in ns, arrival time), and the
    stamps (ns) of the episodes' results, as (tick round trips, episode starts, how many periods are neither).

    A tick round trip: the clock advanced by one tick (the median advance). An episode start: it advanced by two,
    with an episode's result stamped between (the bridge's clock runs on across episodes with one tick left out,
    where the result is stamped: sumo_bridge.node's clock_offset); that period holds the episode's end and the
    simulation's reset, not a tick of the loop. Any other advance (a message the observer missed, a clock that ran
    back) is left out of both and counted."""
    if len(clock) < 2:
        return [], [], 0
    values = np.array([v for v, _ in clock], dtype=np.int64)
    period = np.diff(np.array([a for _, a in clock]))
    advance = np.diff(values)
    ticks = np.rint(advance / np.median(advance))
    ends = np.sort(np.asarray(ended, dtype=np.int64))
    ended_inside = np.searchsorted(ends, values[1:], side="left") > np.searchsorted(ends, values[:-1], side="right")
    one_tick = (ticks == 1) & ~ended_inside
    start = (ticks == 2) & ended_inside
    return period[one_tick].tolist(), period[start].tolist(), int(np.count_nonzero(~one_tick & ~start))


def _tick_line(g: dict) -> str:
    t, e = g["tick_round_trip"], g.get("episode_starts")
    starts = f"; {e['n']} episode starts median {e['median_ms']:.2f} ms, max {e['max_ms']:.2f} ms" if e else ""
    if g.get("clock_periods_left_out"):
        starts += f"; {g['clock_periods_left_out']} periods left out (/clock messages the observer missed)"
    return (f"median {t['median_ms']:.2f} ms, p99 {t['p99_ms']:.2f} ms, max {t['max_ms']:.2f} ms over {t['n']} "
            f"ticks{starts}; {g['graph_summary']}")


def _per_round(ratios: dict) -> str:
    return ", ".join(f"x{x:.2f}" for x in ratios["ratio_per_round"])


def _fallbacks(summary: str) -> int | None:
    try:
        return int(summary.split(":")[-1].split("/")[0])
    except (ValueError, IndexError):
        return None


def _hops(seen: dict, clock: list[tuple[int, float]]) -> dict:
    """Per tick (keyed by the world state's stamp): the hop durations between the observer's arrival times; the
    last hop only to a next tick of the same episode (split_clock_periods), not to the next episode's start."""
    by_key = collections.defaultdict(dict)
    for (key, stamp), t in seen.items():
        by_key[stamp][key] = t
    values = np.array([v for v, _ in clock], dtype=np.int64)
    arrivals = np.array([a for _, a in clock])
    tick = np.median(np.diff(values)) if values.size > 1 else 0
    series = {h: [] for h in HOPS}
    for stamp, a in by_key.items():
        if not all(k in a for k in ("ws", "st", "rl", "cmd")):
            continue
        nxt = arrivals[(arrivals > a["cmd"]) & (values > stamp) & (values < stamp + 1.5 * tick)]
        series["world state -> RL plan"].append(a["rl"] - a["ws"])
        series["world state -> ST plan"].append(a["st"] - a["ws"])
        series["last plan -> command"].append(a["cmd"] - max(a["st"], a["rl"]))   # the supervisor's own part
        if nxt.size:
            series["command -> next tick"].append(nxt[0] - a["cmd"])
    return {h: pct(v) for h, v in series.items() if v}


# ------------------------------------------------------------------------------------------- report
def print_stages(res: dict) -> None:
    for name in ("combined", "st"):
        r = res[name]
        print(f"{name}: {r['tick_ms']:.3f} ms a tick over {r['ticks']} ticks ({r['plans_per_tick']:.2f} ST plans a tick)")
        for k, v in r["stages_ms"].items():
            print(f"  {k:40s} {v:7.3f} ms  {100 * v / r['tick_ms']:5.1f}%")
        print("  of which compiled kernels: " + ", ".join(f"{k} {v:.3f} ms" for k, v in r["kernels_ms"].items())
              + f": {100 * r['kernels_share']:.0f}% of the tick")
    f = res["floor"]
    print(f"floor: simulation tick alone {f['simulation_tick_ms']:.3f} ms; one ST plan median "
          f"{f['st_plan']['median_ms']:.3f} ms (p99 {f['st_plan']['p99_ms']:.3f}); one policy call median "
          f"{f['policy']['median_ms']:.3f} ms")


def markdown(res: dict) -> str:
    """The run as a page (docs/bench_speed.md): every figure from ``res``, with its provenance."""
    only_side_by_side = not any(k in res for k in ("stages", "graph", "graph_hogs"))
    lines = ["# Episodes per second, side by side" if only_side_by_side else "# Where a tick's time goes", "",
             f"Written by `{res['command']}` on {res['date']} at revision {res['code_revision']} "
             f"({res['machine']['cpus']} CPUs, load {res['machine']['load_avg_1min']:.2f} at the start); "
             f"heavy traffic, validation seeds from {res['first_seed']}, the shipped heavy policy. "
             "Timings are wall clock on a shared machine: compare them as ratios within one run.", ""]
    if "stages" in res:
        c, s = res["stages"]["combined"], res["stages"]["st"]
        lines += ["## In-process, per tick", "",
                  "| stage | combined (ms) | share | ST alone (ms) | share |", "|---|---|---|---|---|"]
        for k in c["stages_ms"]:
            sv = s["stages_ms"].get(k)
            lines.append(f"| {k} | {c['stages_ms'][k]:.3f} | {100 * c['stages_ms'][k] / c['tick_ms']:.1f}% | "
                         + (f"{sv:.3f} | {100 * sv / s['tick_ms']:.1f}% |" if sv is not None else "| |"))
        lines.append(f"| **tick** | **{c['tick_ms']:.3f}** | | **{s['tick_ms']:.3f}** | |")
        lines += ["", f"The combined agent plans {c['plans_per_tick']:.2f} times a tick (from x_n on every safe "
                  "rollout, and from x_0). The compiled kernels inside those stages, whose arithmetic decides the "
                  "plans and so cannot change without changing them:", "",
                  "| kernel | combined (ms a tick) | ST alone (ms a tick) |", "|---|---|---|"]
        for k in c["kernels_ms"]:
            lines.append(f"| {k} | {c['kernels_ms'][k]:.3f} | {s['kernels_ms'][k]:.3f} |")
        lines.append(f"| **share of the tick** | **{100 * c['kernels_share']:.0f}%** | "
                     f"**{100 * s['kernels_share']:.0f}%** |")
        f = res["stages"]["floor"]
        lines += ["", f"Alone, on the combined agent's own {f['ticks']} ticks: the simulation (its commands replayed, "
                  f"no agent) {f['simulation_tick_ms']:.3f} ms a tick; one ST plan median "
                  f"{f['st_plan']['median_ms']:.3f} ms (p99 {f['st_plan']['p99_ms']:.3f}); one policy call median "
                  f"{f['policy']['median_ms']:.3f} ms.", ""]
        half = c["tick_ms"] / 2
        kern = sum(c["kernels_ms"].values())
        lines += [f"Half of the combined tick is {half:.3f} ms; the kernels alone take {kern:.3f} ms "
                  + ("(more: twice the speed with the same plans needs faster kernels, not less glue)."
                     if kern >= half else "(less: the rest is glue code)."), ""]
    if "side_by_side" in res:
        sbs = res["side_by_side"]
        rounds = (f"{sbs['episodes']} episodes an agent, {sbs['rounds']} rounds, in each of which every checkout "
                  + ("and variant " if sbs.get("variants") else "") + "ran (the order rotated)")

        def rows(against: dict, label: str, reference_key: str) -> list[str]:
            return [f"| {ag} | {label} | {r[reference_key]:.2f} | {r['episodes_per_s']:.2f} | "
                    f"x{r['ratio']:.2f} | {_per_round(r)} |" for ag in ("st", "combined") for r in [against[ag]]]
        if sbs["baselines"]:
            revs = ", ".join(b["baseline_revision"] for b in sbs["baselines"])
            lines += ["## Against earlier revisions", "", f"{rounds}; this revision against {revs}:", "",
                      "| agent | revision | earlier (episodes/s) | now | ratio | per round |", "|---|---|---|---|---|---|"]
            for b in sbs["baselines"]:
                lines += rows(b, b["baseline_revision"], "baseline_episodes_per_s")
            lines.append("")
        if sbs.get("variants"):
            lines += ["## This revision with other planner parameters", "",
                      f"{rounds}; this revision with other st_planner parameters (`--variant`) against it as "
                      "installed. A variant plans differently: this is the price side of a deliberate plan change "
                      "(docs/qp_tradeoff.md has the episodes' side of the QP's), not a speed-up of the same plans:",
                      "", "| agent | variant | installed (episodes/s) | variant (episodes/s) | ratio | per round |",
                      "|---|---|---|---|---|---|"]
            for v in sbs["variants"]:
                lines += rows(v, f"`{v['variant']}`", "installed_episodes_per_s")
            lines.append("")
            for i, b in enumerate(sbs["baselines"]):
                rev = b["baseline_revision"]
                lines += [f"The same variants against {rev}, from the same rounds:", "",
                          f"| agent | variant | {rev} (episodes/s) | variant (episodes/s) | ratio | per round |",
                          "|---|---|---|---|---|---|"]
                for v in sbs["variants"]:
                    lines += rows(v["against_baselines"][i], f"`{v['variant']}`", "baseline_episodes_per_s")
                lines.append("")
    if "graph" in res:
        g = res["graph"]
        lines += ["## The node graph", "",
                  f"Tick round trip (consecutive /clock messages of an episode, combined agent, {g['episodes']} "
                  f"episodes): {_tick_line(g)}. An episode's start (the period from its predecessor's last tick to "
                  "its first: the episode's end, the simulation's reset) is not a tick of the loop and is counted "
                  "apart.", ""]
        if "graph_hops" in res:
            lines += ["Hops, from an observer subscribed to every topic (a run of its own: the observer's "
                      "callbacks cost CPU beside the graph):", "", "| hop | median (ms) | p99 (ms) |", "|---|---|---|"]
            for h, v in res["graph_hops"]["hops"].items():
                lines.append(f"| {h} | {v['median_ms']:.2f} | {v['p99_ms']:.2f} |")
            lines.append("")
    runs = [g for g in (res.get("graph"), *res.get("graph_priorities", []), *res.get("graph_hogs", [])) if g]
    if runs:
        lines += [] if "graph" in res else ["## The node graph", ""]
        lines += ["Every graph run of this page, by the CPU priority of the loop's nodes (merge_run --loop-priority; "
                  "the observer takes fifo too when the loop does, so that its own wait for a CPU is not counted). "
                  "The last column is what this page called the tick round trip until 2026-12-25: every period "
                  "between /clock messages, the episode starts included:",
                  "", "| the loop's priority | busy processes beside it | episodes | ticks | median (ms) | p99 (ms) | "
                  "max (ms) | episode starts: median / max (ms) | every /clock period: p99 (ms) | "
                  "fallback / rejected |", "|---|---|---|---|---|---|---|---|---|---|"]
        for g in runs:
            t, e, every = g["tick_round_trip"], g.get("episode_starts"), g.get("every_clock_period")
            lines.append(f"| {g.get('loop_priority', 'normal')} | {g['hogs']} | {g['episodes']} | {t['n']} | "
                         f"{t['median_ms']:.2f} | {t['p99_ms']:.2f} | {t['max_ms']:.2f} | "
                         + (f"{e['median_ms']:.2f} / {e['max_ms']:.2f}" if e else "-") + " | "
                         + (f"{every['p99_ms']:.2f}" if every else "-") + " | "
                         f"{g['graph_summary'].rpartition(':')[2].strip()} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    from .agents import default_model_dir
    ap = argparse.ArgumentParser(prog="merge_bench_speed", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=20, help="heavy episodes per measurement")
    ap.add_argument("--baseline", type=Path, action="append", default=[],
                    help="a built checkout of another revision to compare with (repeatable)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds, each measuring every checkout and variant once")
    ap.add_argument("--graph", action="store_true", help="the node graph's tick and hops")
    ap.add_argument("--graph-episodes", type=int, default=5)
    ap.add_argument("--hogs", type=int, default=0, help="busy processes beside a graph run")
    ap.add_argument("--hog-episodes", type=int, default=100)
    ap.add_argument("--loop-priority", action="append", default=[], type=priority_arg("normal", "nice:N", "fifo:N"),
                    help="a CPU priority of the loop's nodes (merge_run --loop-priority, repeatable) to measure "
                         "beside normal: a graph run at it after the normal one, and a run with --hogs at each")
    ap.add_argument("--variant", action="append", default=[], metavar='"NAME:=VALUE ..."',
                    help="this checkout with these st_planner parameters, measured in the same rounds as it and "
                         "any --baseline (repeatable)")
    ap.add_argument("--no-stages", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path, help="the run as a page (docs/bench_speed.md)")
    a = ap.parse_args(argv)
    for name in ("episodes", "rounds", "graph_episodes", "hog_episodes"):
        if getattr(a, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    if a.hogs < 0:
        ap.error("--hogs must be >= 0")
    for priority in a.loop_priority:
        refused = priority_refused(priority)
        if refused:
            ap.error(f"--loop-priority {refused}")
    for b in a.baseline:
        if not (b / "install" / "setup.bash").is_file():
            ap.error(f"--baseline {b}: not a built checkout (run scripts/setup.sh in it)")
    variants = []
    for text in a.variant:
        try:
            variants.append(planner_variant(text))
        except ConfigError as exc:
            ap.error(str(exc))
    model_dir = default_model_dir("heavy")
    res: dict = {"machine": {"cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]},
                 "first_seed": FIRST_SEED, "traffic": "heavy"}
    if not a.no_stages:
        res["stages"] = bench_stages(model_dir, a.episodes)
        print_stages(res["stages"])
    if a.baseline or variants:
        here = Path(__file__).resolve()
        here = next(p for p in here.parents if (p / "scripts" / "env.sh").is_file() and (p / "src").is_dir())
        res["side_by_side"] = sbs = bench_side_by_side([b.resolve() for b in a.baseline], here, a.episodes,
                                                       a.rounds, model_dir, variants)
        comparisons = [(f"this revision against {b['baseline_revision']}", b, "baseline_episodes_per_s")
                       for b in sbs["baselines"]]
        for v in sbs["variants"]:
            comparisons += [(f"{v['variant']} against the installed planner", v, "installed_episodes_per_s"),
                            *((f"{v['variant']} against {b['baseline_revision']}", b, "baseline_episodes_per_s")
                              for b in v["against_baselines"])]
        for what, against, reference_key in comparisons:
            for ag in ("st", "combined"):
                r = against[ag]
                print(f"{ag}, {what}: {r['episodes_per_s']:.2f} against {r[reference_key]:.2f} episodes/s, "
                      f"x{r['ratio']:.2f} (per round: {_per_round(r)})")
    priorities = ["normal", *(p for p in a.loop_priority if p != "normal")]
    if a.graph:
        res["graph"] = g = graph_run(model_dir, a.graph_episodes, hops=False)
        print(f"graph tick round trip: {_tick_line(g)}")
        res["graph_hops"] = gh = graph_run(model_dir, a.graph_episodes, hops=True)
        print("hops (an observer on every topic, which costs CPU itself):")
        for h, v in gh["hops"].items():
            print(f"  {h:28s} median {v['median_ms']:.2f} ms  p99 {v['p99_ms']:.2f} ms")
        res["graph_priorities"] = []
        for priority in priorities[1:]:
            res["graph_priorities"].append(g := graph_run(model_dir, a.graph_episodes, hops=False, priority=priority))
            print(f"graph, its loop at {priority}: {_tick_line(g)}")
    if a.hogs:
        res["graph_hogs"] = []
        for priority in priorities:
            res["graph_hogs"].append(g := graph_run(model_dir, a.hog_episodes, hops=False, hogs=a.hogs,
                                                    priority=priority))
            print(f"graph with {a.hogs} busy processes beside it, its loop at {priority}, {a.hog_episodes} episodes: "
                  f"{_tick_line(g)}")
    from merge_world.provenance import provenance
    res = {**provenance(), **res}
    for path, b in zip(a.baseline, res.get("side_by_side", {}).get("baselines", [])):
        # a baseline by its revision: a path of this machine means nothing elsewhere
        res["command"] = res["command"].replace(shlex.quote(str(path)), f"CHECKOUT@{b['baseline_revision']}")
    for path, text in ((a.json, json.dumps(res, indent=2) + "\n"), (a.markdown, markdown(res) + "\n")):
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
