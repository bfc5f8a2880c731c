"""merge_launch.bench_recording's accounting: a process tree's CPU time from /proc, and the per-arm figures."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from merge_launch import bench_recording

BURN = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.5:\n    pass\ntime.sleep(60)\n"


def test_tree_cpu_counts_live_descendants_and_nothing_else():
    idle = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    # a grandchild that burns 0.5 s of CPU, then sleeps: counted for the middle process's tree
    middle = subprocess.Popen([sys.executable, "-c", f"import subprocess, sys, time\n"
                               f"subprocess.Popen([sys.executable, '-c', {BURN!r}])\ntime.sleep(60)\n"],
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while bench_recording.tree_cpu_s(middle.pid) < 0.5 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert bench_recording.tree_cpu_s(middle.pid) >= 0.5
        assert bench_recording.tree_cpu_s(idle.pid) < 0.3       # a sibling tree: only its own start-up
        assert bench_recording.tree_cpu_s(os.getpid()) >= 0.5   # the test's own tree holds both
    finally:
        idle.kill()
        os.killpg(middle.pid, signal.SIGKILL)   # the grandchild too
        idle.wait()
        middle.wait()


def test_arm_figures_compare_each_recording_arm_with_the_paused_runs_of_the_same_seeds():
    import numpy as np
    rng = np.random.default_rng(0)

    def run(period_ms, graph_cpu, recorders_cpu, recording_cpu):
        return {"periods_ms": np.full(100, period_ms), "graph_cpu_s": graph_cpu, "recorder_cpu_s": recorders_cpu,
                "recording_recorder_cpu_s": recording_cpu}
    # every seed: paused 10 ms ticks; recording 10.4 ms (+4%); the graph's CPU 1.00 -> 1.01 s, the recorders'
    # 0.01 s paused (both idle) and 0.05 s recording (0.045 s the recording one's)
    done = [{"off": run(10.0, 1.0, 0.01, 0.0), "on": run(10.4, 1.01, 0.05, 0.045)} for _ in range(5)]
    f = bench_recording.arm_figures(done, "on", rng)
    assert abs(f["overhead_episode_time_median_of_pairs"] - 0.04) < 1e-9
    assert abs(f["overhead_tick_median_median_of_pairs"] - 0.04) < 1e-9
    assert abs(f["overhead_cpu"] - (1.01 + 0.05 - 1.0 - 0.01)) < 1e-9            # against the paused recorders
    assert abs(f["overhead_cpu_vs_no_recorder"] - (1.01 + 0.045 - 1.0)) < 1e-9   # the recording one's whole CPU
    assert abs(f["recorder_cpu_ms_per_tick_recording"] - 1e3 * 5 * 0.05 / 500) < 1e-9
    assert f["overhead_episode_time_median_ci95"] == [f["overhead_episode_time_median_of_pairs"]] * 2  # no spread



@pytest.mark.slow
@pytest.mark.graph
def test_a_one_pair_run_measures_both_arms(tmp_path):
    """The benchmark itself, at its smallest (scripts/bench.py runs it too): one seed, paused and recording."""
    out = tmp_path / "rec.json"
    run = subprocess.run([sys.executable, "-m", "merge_launch.bench_recording", "--pairs", "1", "--warmup", "0",
                          "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    res = json.loads(out.read_text())
    assert res["pairs"] == 1 and res["ticks_per_arm"] > 0 and res["recorded_episodes"] == 1, res
    assert res["recorded_episodes_missing"] == [] and not res["lost_messages"], res
