"""scripts/bench_recording.py's CPU accounting: a process tree's CPU time from /proc."""
from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("bench_recording", ROOT / "scripts" / "bench_recording.py")
bench_recording = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench_recording)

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
