"""Progress bars of the long jobs (evaluation, the paper's tables, the Pareto grid, soak, model selection,
training): one rule for when a bar shows, so that every job behaves alike.

    with progress(total=len(seeds), desc="st on heavy") as bar:
        for seed in seeds:
            ...
            bar.update(1)
            write_above("a line for stdout")   # not print(): it would land in the middle of the bar

The rule: a bar shows when stderr is a terminal and the job is not in CI (the environment variable CI unset or
false-y: "", 0, false, no, off; CI=true or CI=1 mean CI). Bars go to stderr only: stdout carries the tables and
JSON that users pipe, and stays byte-for-byte what it is without a bar. MERGE_PROGRESS overrides the rule:
MERGE_PROGRESS=0 (false, no, off) never shows a bar; MERGE_PROGRESS=1 (true, yes, on) always does, also when stderr
is not a terminal (a log someone tails), and then redraws at most every LOG_REFRESH_S seconds.

A hidden bar is a disabled tqdm: update(), set_description() and close() cost nothing, so the jobs call them
unconditionally.
"""
from __future__ import annotations

import os
import sys

from tqdm import tqdm

FALSE_WORDS = ("", "0", "false", "no", "off")
LOG_REFRESH_S = 30.0   # off a terminal each redraw is a new chunk of the log: rarely, not ten times a second


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):   # no isatty, or a closed stream
        return False


def _columns(stream) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0


def progress_enabled(stream=None) -> bool:
    """Whether a bar on ``stream`` (default sys.stderr) shows: MERGE_PROGRESS if set, else a terminal outside CI."""
    forced = os.environ.get("MERGE_PROGRESS", "").strip().lower()
    if forced:
        return forced not in FALSE_WORDS
    if os.environ.get("CI", "").strip().lower() not in FALSE_WORDS:
        return False
    return _is_terminal(sys.stderr if stream is None else stream)


def progress(iterable=None, *, total=None, desc: str = "", unit: str = "episode", leave: bool = True,
             **tqdm_options) -> tqdm:
    """A tqdm bar on stderr, shown by the rule of this module (hidden otherwise, and when there is nothing to do:
    total 0, e.g. every cell cached); ``tqdm_options`` go to tqdm."""
    shown = progress_enabled(sys.stderr) and total != 0
    sized_terminal = _is_terminal(sys.stderr) and _columns(sys.stderr) > 0
    if shown and not _is_terminal(sys.stderr):
        tqdm_options["mininterval"] = max(tqdm_options.get("mininterval", 0.1), LOG_REFRESH_S)
    if shown and not sized_terminal:
        # a pipe, or a terminal that reports a 0 x 0 size (`script` without a terminal of its own): tqdm would take
        # that size and draw nothing
        tqdm_options.setdefault("ncols", 80)
        tqdm_options.setdefault("nrows", 24)
    return tqdm(iterable, total=total, desc=desc, unit=unit, leave=leave, file=sys.stderr, disable=not shown,
                dynamic_ncols=sized_terminal, **tqdm_options)


def write_above(line: str, file=None) -> None:
    """print(line, flush=True) that keeps an active bar intact: the bar is cleared, the line written, the bar
    redrawn. The bytes on ``file`` (default sys.stdout) are those print would write."""
    out = sys.stdout if file is None else file
    tqdm.write(line, file=out)
    out.flush()


def bars_set_aside():
    """A context for code that writes to the terminal on its own (a library's log lines at start-up): active bars
    are cleared on entry and redrawn on exit, so its lines do not run into a bar."""
    return tqdm.external_write_mode(file=sys.stderr)
