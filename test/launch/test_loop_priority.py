"""merge_run --loop-priority: the bridge's and the agent's processes at the CPU priority asked for (SCHED_FIFO for a
real-time loop), the other nodes at theirs; a priority this machine does not grant fails the run before any node
starts, naming the reason."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from merge_launch.description import load_graph
from merge_launch.launch import Run
from merge_launch.processes import Processes, priority_arg, priority_problem, priority_refused

ROOT = Path(__file__).resolve().parents[2]
# a node stand-in that reports the scheduling policy, real-time priority and nice value it was started with
REPORT = "import os, time; print(os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.nice(0), flush=True)"


@pytest.mark.parametrize("text", ["normal", "idle", "nice:10", "nice:-20", "fifo:1", "fifo:99"])
def test_the_priorities_parse(text):
    assert priority_problem(text) is None


@pytest.mark.parametrize("text, named", [("fifo:0", "1..99"), ("fifo:100", "1..99"), ("fifo:x", "1..99"),
                                         ("fifo:\u00b2", "1..99"), ("fifo:\u0663", "1..99"), ("fifo:+5", "1..99"),
                                         ("fifo: 5", "1..99"), ("nice:--5", "-20..19"), ("nice:20", "-20..19"),
                                         ("nice:", "-20..19"), ("realtime", "expected"), ("FIFO:10", "expected")])
def test_a_bad_priority_names_the_rule(text, named):
    assert named in priority_problem(text)


def test_each_option_takes_only_its_own_priorities():
    record = priority_arg("idle", "nice:N", "normal")
    with pytest.raises(argparse.ArgumentTypeError, match="expected idle, nice:N, normal"):
        record("fifo:10")   # the recorder is never real-time
    loop = priority_arg("normal", "nice:N", "fifo:N")
    assert [loop(t) for t in ("fifo:10", "fifo:010", "nice:-0", "normal")] == ["fifo:10", "fifo:10", "nice:0", "normal"]


def _started(tmp_path, agent: str, loop_priority: str) -> dict[str, tuple[int, int, int]]:
    """Every node of ``agent`` plus one more, started by Run.start_node with the stand-in's command: name ->
    (policy, real-time priority, nice) as each process saw them."""
    graph = load_graph(str(ROOT / "src" / "merge_launch" / "config" / "graph.yaml"))
    run = Run(graph, agent, Processes(tmp_path), loop_priority=loop_priority)
    run.command = lambda name, overrides=(): [sys.executable, "-c", REPORT]
    other = next(n for n in graph.nodes if n != graph.bridge and n not in run.agent_nodes)
    names = [graph.bridge, *run.agent_nodes, other]
    for n in names:
        run.start_node(n)
    seen = {}
    for n in names:
        run.processes.procs[n].wait(timeout=30)
        policy, rt, nice = run.processes.log(n).read_text().split()
        seen[n] = int(policy), int(rt), int(nice)
    seen["other"] = seen.pop(other)
    return seen


@pytest.mark.skipif(priority_refused("fifo:7") is not None, reason="this machine grants no SCHED_FIFO (the test "
                                                                     "below checks the run's refusal instead)")
def test_the_loop_runs_real_time_and_the_other_nodes_do_not(tmp_path):
    seen = _started(tmp_path, "combined", "fifo:7")
    other = seen.pop("other")
    assert seen and all(s == (os.SCHED_FIFO, 7, os.nice(0)) for s in seen.values()), seen
    assert other[:2] == (os.sched_getscheduler(0), 0)


def test_a_nice_loop_is_niced_and_normal_is_as_the_launcher(tmp_path):
    base = os.nice(0)
    seen = _started(tmp_path, "st", "nice:5")
    other = seen.pop("other")
    assert all(s[2] == min(base + 5, 19) for s in seen.values()), seen
    assert other[2] == base
    assert all(s[2] == base for s in _started(tmp_path / "n", "st", "normal").values())


def test_a_restarted_node_comes_back_at_its_priority(tmp_path):
    procs = Processes(tmp_path)
    cmd = [sys.executable, "-c", REPORT]
    procs.start("bridge", cmd, "nice:3")
    procs.procs["bridge"].wait(timeout=30)
    procs.start("bridge", cmd, log_name="bridge.restart")   # as a fault's restart starts it
    procs.procs["bridge"].wait(timeout=30)
    first, again = ((procs.log_dir / f"{n}.log").read_text().split() for n in ("bridge", "bridge.restart"))
    assert first == again and int(first[2]) == min(os.nice(0) + 3, 19)


def _without_privilege() -> None:
    """In a child before exec: no SCHED_FIFO and no negative nice for it and what it starts (rtprio and nice limits
    of 0, and no CAP_SYS_NICE, which root has: dropped from the bounding set, so the exec'd program lacks it)."""
    import ctypes
    import resource
    PR_CAPBSET_DROP, CAP_SYS_NICE = 24, 23
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_CAPBSET_DROP, CAP_SYS_NICE)   # fails harmlessly unprivileged
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    resource.setrlimit(resource.RLIMIT_NICE, (0, 0))


@pytest.mark.parametrize("priority, needs", [("fifo:10", "ulimit -r"), ("nice:-5", "ulimit -e")])
def test_a_loop_priority_the_machine_refuses_fails_the_run_before_any_node_starts(tmp_path, priority, needs):
    cmd = [sys.executable, "-m", "merge_launch.run", "--agent", "combined", "--episodes", "1", "--no-record",
           "--loop-priority", priority]
    env = dict(os.environ, MERGE_LOG_DIR=str(tmp_path / "log"))
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120,
                       preexec_fn=_without_privilege)
    assert r.returncode == 2, r.stderr[-2000:]
    assert f"--loop-priority {priority} is not permitted" in r.stderr and needs in r.stderr, r.stderr
    assert not (tmp_path / "log").exists(), "a node was started"


def test_a_node_its_priority_is_refused_to_is_a_configuration_error_naming_it(tmp_path):
    """What the run's check prevents, should the machine change its mind after it: the node's start fails as a
    ConfigError (merge_run: exit 2 with the reason), not as subprocess's bare 'Exception occurred in preexec_fn'."""
    code = ("import sys; from merge_launch.processes import Processes; from merge_world.config import ConfigError\n"
            "try:\n    Processes(__import__('pathlib').Path(sys.argv[1])).start('st_planner', ['true'], 'nice:-5')\n"
            "except ConfigError as exc:\n    print(exc); sys.exit(2)\n")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=60,
                       preexec_fn=_without_privilege)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "node st_planner could not be started at CPU priority nice:-5" in r.stdout and "ulimit -e" in r.stdout
