"""The long jobs' progress bars (merge_world.progress): shown on a terminal only, never in CI or when piped, on
stderr only; and a real job (scripts/evaluate.py) draws one with its rate on a terminal while its stdout stays the
same bytes whether a bar was drawn or not."""
from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# a job of three 0.2 s steps: long enough for tqdm (0.1 s between redraws) to draw the bar mid-way
THREE_STEPS = ("import time; from merge_world.progress import progress, write_above\n"
               "with progress(total=3, desc='steps', unit='step') as bar:\n"
               "    for k in range(3):\n"
               "        time.sleep(0.2); bar.update(1); write_above(f'line {k}')\n")
BAR = re.compile(r"\d+/3 \[[^\]]*(step/s|s/step)\]")   # tqdm's "2/3 [00:00<00:00, 4.98step/s]"


def environment(**overrides) -> dict:
    """This process's environment without the variables of the rule (the suite may itself run in CI), plus
    ``overrides``."""
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "MERGE_PROGRESS")}
    return {**env, **overrides}


def run_on_terminal(cmd: list[str], env: dict, timeout: float = 60.0) -> tuple[int, bytes]:
    """Run ``cmd`` with stdin, stdout and stderr on a new pseudo-terminal of 100 x 24; everything it wrote there
    (with the terminal's \\r\\n line ends)."""
    controller, terminal = pty.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(cmd, stdin=terminal, stdout=terminal, stderr=terminal, env=env, cwd=ROOT)
    os.close(terminal)
    out, deadline = [], time.monotonic() + timeout
    try:
        while True:
            ready, _, _ = select.select([controller], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                proc.kill()
                pytest.fail(f"{cmd} still running after {timeout} s; so far: {b''.join(out)[-2000:]!r}")
            try:
                chunk = os.read(controller, 65536)
            except OSError:   # EIO: the last process holding the terminal has closed it
                break
            if not chunk:
                break
            out.append(chunk)
    finally:
        os.close(controller)
    return proc.wait(timeout=timeout), b"".join(out)


def shown_lines(raw: bytes) -> list[str]:
    """The lines as a terminal leaves them: each carriage return goes back to the line's start and what follows
    overwrites what was there."""
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", raw.decode())   # cursor movements, if any
    lines = []
    for line in text.replace("\r\n", "\n").split("\n"):
        screen = ""
        for part in line.split("\r"):
            screen = part + screen[len(part):]
        lines.append(screen.rstrip())
    return lines


def test_a_terminal_shows_the_bar_and_the_lines_above_it_intact():
    rc, raw = run_on_terminal([sys.executable, "-c", THREE_STEPS], environment())
    assert rc == 0, raw
    assert BAR.search(raw.decode()), raw
    lines = shown_lines(raw)
    # each line written while the bar was up stands alone on its row; the finished bar stays last
    assert [ln for ln in lines if ln.startswith("line")] == ["line 0", "line 1", "line 2"], lines
    assert re.match(r"steps: 100%\|.*\| 3/3 ", [ln for ln in lines if ln][-1]), lines


@pytest.mark.parametrize("ci", ["true", "1", "TRUE"])
def test_ci_is_quiet_even_on_a_terminal(ci):
    rc, raw = run_on_terminal([sys.executable, "-c", THREE_STEPS], environment(CI=ci))
    assert rc == 0 and shown_lines(raw)[:3] == ["line 0", "line 1", "line 2"] and b"step" not in raw, raw


@pytest.mark.parametrize("ci", ["", "0", "false"])
def test_a_false_ci_value_is_not_ci(ci):
    rc, raw = run_on_terminal([sys.executable, "-c", THREE_STEPS], environment(CI=ci))
    assert rc == 0 and BAR.search(raw.decode()), raw


def test_merge_progress_0_turns_the_bar_off_on_a_terminal():
    rc, raw = run_on_terminal([sys.executable, "-c", THREE_STEPS], environment(MERGE_PROGRESS="0"))
    assert rc == 0 and b"step" not in raw, raw


def test_piped_output_has_no_bar_and_stdout_is_what_print_writes():
    proc = subprocess.run([sys.executable, "-c", THREE_STEPS], capture_output=True, env=environment(), timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == b"line 0\nline 1\nline 2\n" and proc.stderr == b"", proc


def test_merge_progress_1_draws_the_bar_on_stderr_without_a_terminal_and_leaves_stdout_alone():
    proc = subprocess.run([sys.executable, "-c", THREE_STEPS], capture_output=True, timeout=60,
                          env=environment(MERGE_PROGRESS="1", CI="true"))   # the opt-in wins over CI too
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == b"line 0\nline 1\nline 2\n", proc.stdout
    # off a terminal the bar is redrawn rarely (merge_world.progress.LOG_REFRESH_S): here once, at the end
    assert re.search(rb"steps: 100%\|.*\| 3/3 ", proc.stderr), proc.stderr


def test_the_rule_in_this_process(monkeypatch):
    from merge_world.progress import progress, progress_enabled

    class Terminal:
        def isatty(self):
            return True
    for name in ("CI", "MERGE_PROGRESS"):
        monkeypatch.delenv(name, raising=False)
    with open(os.devnull, "w") as not_a_terminal:
        assert progress_enabled(Terminal()) and not progress_enabled(not_a_terminal)
        monkeypatch.setenv("CI", "true")
        assert not progress_enabled(Terminal())
        monkeypatch.setenv("MERGE_PROGRESS", "on")
        assert progress_enabled(Terminal()) and progress_enabled(not_a_terminal)
        assert progress(total=0).disable   # nothing to do (every cell cached): no bar even when asked for one
    monkeypatch.setenv("MERGE_PROGRESS", "off")
    assert not progress_enabled(Terminal())
    bar = progress(total=2)   # a hidden bar: a disabled tqdm that takes every call and draws nothing
    bar.update(1)
    bar.set_description("x")
    bar.close()
    assert bar.disable


class CountingBar:
    """Records each update of the bar the evaluation was given."""

    def __init__(self):
        self.updates = []

    def update(self, n=1):
        self.updates.append(n)


@pytest.mark.slow   # the pool's results: test_evaluate_backends.py; the bar on a terminal: the next test
def test_a_pooled_evaluation_advances_the_bar_per_finished_job_with_the_same_results():
    from merge_offline.evaluation import evaluate
    bar = CountingBar()
    pooled = evaluate("st", "low", 2, 10_000_000, workers=2, bar=bar)
    assert bar.updates == [1, 1]   # two jobs of one episode each: the bar moves twice, not once at the end
    assert pooled == evaluate("st", "low", 2, 10_000_000, workers=1)


def test_evaluate_on_a_terminal_draws_a_bar_with_its_rate_and_prints_the_same_stdout_as_when_piped():
    cmd = [sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--agent", "st", "--traffic", "low",
           "--episodes", "2", "--workers", "1", "--seed", "10000000"]   # validation seeds: CI does not look at test
    rc, raw = run_on_terminal(cmd, environment(), timeout=120)
    assert rc == 0, raw[-3000:]
    assert re.search(r"st on low: +\d+%\|.*\| [12]/2 \[[^\]]*[\d.]+(episode/s|s/episode)\]", raw.decode()), raw
    piped = subprocess.run(cmd, capture_output=True, env=environment(), timeout=120)
    assert piped.returncode == 0, piped.stderr
    for bar_mark in (b"\r", b"%|", b"episode/s", b"s/episode", "\u2588".encode()):
        assert bar_mark not in piped.stderr + piped.stdout, (bar_mark, piped.stderr)

    def results(lines):   # the summary less its wall-time line (a timing: differs run to run)
        return [ln for ln in lines if ln and not ln.startswith("  wall ")]
    on_terminal = results(shown_lines(raw))
    assert on_terminal == results(piped.stdout.decode().split("\n")), (on_terminal, piped.stdout)
    assert on_terminal[0] == "st on low, seeds 10000000..10000001 (2 episodes)" and len(on_terminal) > 5
