"""The launcher fails loudly: bad CLI values get a usage error naming them, a node that stops on a bad parameter
shows its reason on the console and fails the run, and no node outlives a launcher killed with kill -9."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from graph_helpers import ROOT

pytestmark = pytest.mark.graph
RUN_GRAPH = [sys.executable, str(ROOT / "scripts" / "run_graph.py")]


@pytest.mark.parametrize("args, named", [
    (["--episodes", "0"], "--episodes: must be >= 1, got 0"),
    (["--episodes", "-1"], "--episodes: must be >= 1, got -1"),
    (["--seed", "-3"], "--seed: must be >= 0"),
    (["--deadline", "nan"], "--deadline: must be a finite number > 0"),
    (["--param", "nosuchnode:x:=1"], "--param 'nosuchnode:x:=1': expected NODE:NAME:=VALUE with NODE one of"),
    (["--param", "st_planner:w5=1"], "--param 'st_planner:w5=1': expected NODE:NAME:=VALUE"),
])
def test_bad_command_line_values_are_usage_errors(args, named):
    proc = subprocess.run(RUN_GRAPH + ["--no-record", *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and named in proc.stderr, proc.stderr[-2000:]


def test_a_node_that_stops_on_a_bad_parameter_fails_the_run_with_its_reason():
    proc = subprocess.run(RUN_GRAPH + ["--no-record", "--episodes", "1", "--timeout", "120",
                                       "--param", "ddpg_policy:rollout_ticks:=0"],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode != 0
    assert "node ddpg_policy exited early with code 2" in proc.stderr, proc.stderr[-3000:]
    assert "rollout_ticks must be in [1, 1000]" in proc.stderr, proc.stderr[-3000:]


def test_no_node_outlives_a_launcher_killed_with_sigkill():
    launcher = subprocess.Popen(RUN_GRAPH + ["--no-record", "--episodes", "50", "--timeout", "300"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = ""
        end = time.monotonic() + 120
        while "episode   1" not in line and time.monotonic() < end:   # the graph is up and running episodes
            line = launcher.stdout.readline()
        assert "episode   1" in line, "the graph did not run an episode"
        children = [int(p) for p in subprocess.run(["pgrep", "-P", str(launcher.pid)], capture_output=True,
                                                   text=True).stdout.split()]
        assert len(children) >= 4, children   # bridge, st_planner, ddpg_policy, supervisor
        launcher.send_signal(signal.SIGKILL)
        launcher.wait(timeout=10)
        end = time.monotonic() + 20
        alive = children
        while alive and time.monotonic() < end:
            time.sleep(0.2)
            alive = [p for p in alive if os.path.exists(f"/proc/{p}") and
                     open(f"/proc/{p}/stat").read().split()[2] != "Z"]
        assert not alive, f"node processes outlived the launcher: {[describe(p) for p in alive]}"
    finally:
        if launcher.poll() is None:
            launcher.kill()
        for p in children if "children" in locals() else []:
            if os.path.exists(f"/proc/{p}"):
                os.kill(p, signal.SIGKILL)   # a survivor must not run on into the next test


def describe(pid: int) -> str:
    """What a surviving process is and where it waits (for the failure message)."""
    def read(name: str) -> str:
        try:
            return open(f"/proc/{pid}/{name}").read()
        except OSError as exc:
            return f"({exc.strerror})"
    state = next((line for line in read("status").splitlines() if line.startswith("State:")), "State: ?")
    return f"{pid} {read('cmdline').replace(chr(0), ' ')[:160]} {state} wchan={read('wchan')}"


def test_an_unwritable_recording_path_stops_the_run_before_it_starts(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    proc = subprocess.run(RUN_GRAPH + ["--record", str(blocker / "rec.mcap"), "--episodes", "1"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "cannot write the recording" in proc.stderr, proc.stderr[-2000:]
    assert "graph:" not in proc.stdout   # nothing was started


def test_a_recording_that_could_not_be_written_fails_the_run():
    """/dev/full: every write fails with ENOSPC, as on a full disk. The episode still runs to its end."""
    proc = subprocess.run(RUN_GRAPH + ["--record", "/dev/full", "--record-in", "process", "--markers", "none",
                                       "--episodes", "1", "--timeout", "150"],
                          capture_output=True, text=True, timeout=200)
    assert proc.returncode == 3, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "episode   1" in proc.stdout and "recording lost:" in proc.stderr, proc.stderr[-2000:]


# a node whose shutdown never ends: in Python (a sleep that resumes after each signal) or inside C code that never
# returns to the interpreter, so that the Python-level signal handler cannot run at all (a mutex locked twice)
HANGING_SHUTDOWN = """
import ctypes, sys, time
from merge_world.ros_io import stop_on_signals
signals = stop_on_signals(grace_s=1.0)
def shutdown_that_hangs():
    if sys.argv[1] == "python":
        time.sleep(120)
    mutex = ctypes.create_string_buffer(64)   # zeros: PTHREAD_MUTEX_INITIALIZER
    libc = ctypes.CDLL("libc.so.6")
    libc.pthread_mutex_lock(mutex)
    print("ready", flush=True)
    libc.pthread_mutex_lock(mutex)
if sys.argv[1] == "python":
    print("ready", flush=True)
shutdown_that_hangs()
"""


@pytest.mark.parametrize("where", ["python", "c"])
def test_a_node_whose_shutdown_hangs_exits_after_its_grace_with_its_stacks_in_the_log(where):
    proc = subprocess.Popen([sys.executable, "-c", HANGING_SHUTDOWN, where], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, (proc.returncode, err[-2000:])
    assert "shutdown_that_hangs" in err and "Timeout" in err, err[-2000:]


def test_a_shutdown_that_hangs_past_faulthandlers_watchdog_is_ended_by_the_kernel():
    """The interpreter's finalization stops faulthandler's watchdog; a teardown that blocks after it (a
    middleware's) is ended by SIGALRM, armed with the deadline (here: the watchdog cancelled, then a hang)."""
    code = ("import faulthandler, os, signal, time\n"
            "from merge_world.ros_io import BACKSTOP_S, stop_on_signals\n"
            "flag = stop_on_signals(grace_s=1.0)\n"
            "print('ready', flush=True)\n"
            "while not flag['stop']:\n    time.sleep(0.05)\n"
            "faulthandler.cancel_dump_traceback_later()\n"
            "time.sleep(120)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        proc.communicate(timeout=30)
        waited = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGALRM, proc.returncode
    assert 2.5 <= waited < 20, waited    # 1 s of grace + 2 s of backstop, not the 120 s sleep


def test_another_handled_signal_neither_stops_a_node_nor_arms_its_deadline():
    """An integrator's own handler (here for SIGHUP) runs; the node goes on (the deadline is for SIGINT/SIGTERM)."""
    code = ("import os, signal, time\n"
            "from merge_world.ros_io import stop_on_signals\n"
            "flag = stop_on_signals(grace_s=1.0)\n"
            "got = []\n"
            "signal.signal(signal.SIGHUP, lambda s, f: got.append(s))\n"
            "os.kill(os.getpid(), signal.SIGHUP)\n"
            "time.sleep(2.0)\n"
            "print('stop' if flag['stop'] else 'running', len(got), flush=True)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and proc.stdout.split() == ["running", "1"], proc.stdout + proc.stderr
