"""A run report in one HTML file (the figures embedded as PNG data URIs), from a recording or from evaluate results.

    source scripts/env.sh && python scripts/report.py runs/recordings/REC.mcap [-o report.html] [--png-dir [DIR]]
        [--ticks 10,40,80 | --tick-count 4] [--episodes 1,3] [--max-episodes 20]
    python scripts/report.py runs/eval/all.json [more.json ...] [--baseline st] [-o report.html]

A recording (.mcap, or any file starting with MCAP's magic) gets a summary across its episodes and one section per
episode: the S-T diagram of the executed path with the ST and RL plans and the obstacles' predicted bands at
chosen ticks, speed / acceleration / jerk, the rule of Algorithm 1 at each tick, the outcome and the metrics
(recorded, and recomputed from the world states). Evaluate results (scripts/evaluate.py --json; several files
are pooled) get the same summary plots per agent and the per-seed differences of each agent minus --baseline.

Exit code: 0 the report was written; 2 an input cannot be used (missing, truncated or corrupt file, a recording
without world states, not an evaluate result) or a usage error: the message names the file and the problem.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from merge_world.cli import at_least

MCAP_MAGIC = b"\x89MCAP"


def int_list(text: str) -> list[int]:
    try:
        values = [int(x) for x in text.replace(" ", "").split(",") if x]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers >= 0, got {text!r}")
    return values


def is_recording(path: Path) -> bool:
    """An .mcap name, or MCAP's magic at the start of the file: anything else is read as JSON."""
    if path.suffix == ".mcap":
        return True
    try:
        with open(path, "rb") as f:
            return f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return False


def write_report(report, out: Path, png_dir: Path | None) -> list[Path]:
    """The HTML file, and each figure as ``png_dir/<name>.png`` with ``provenance.json`` (the command, date and code
    revision that drew them, which the HTML shows too) when asked; the paths written."""
    import json

    from merge_world.provenance import provenance

    from .html import document
    made = provenance()
    info = [*report.info, ("command", made["command"]), ("generated", made["date"]),
            ("code revision", made["code_revision"])]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(document(report.title, info, report.sections))
    written = [out]
    if png_dir is not None:
        png_dir.mkdir(parents=True, exist_ok=True)
        for fig in report.figures():
            (png_dir / f"{fig.name}.png").write_bytes(fig.png)
            written.append(png_dir / f"{fig.name}.png")
        (png_dir / "provenance.json").write_text(json.dumps({**made, "report": dict(report.info),
                                                             "figures": [f.name for f in report.figures()]},
                                                            indent=2) + "\n")
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="merge_report", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", type=Path, help="one recording (.mcap), or evaluate --json files")
    ap.add_argument("-o", "--out", type=Path, help="the HTML file (default: the first input with .html)")
    ap.add_argument("--png-dir", nargs="?", const="", default=None, metavar="DIR",
                    help="also write every figure as a PNG here (no DIR: <out stem>_figures beside the report)")
    ap.add_argument("--ticks", type=int_list, help="ticks to draw the plans and predicted obstacles at (every "
                    "episode; default: --tick-count ticks evenly spaced)")
    ap.add_argument("--tick-count", type=at_least(1), default=4, help="evenly spaced ticks per episode (default 4)")
    ap.add_argument("--episodes", type=int_list, help="episode ids that get their own section (default: all)")
    ap.add_argument("--max-episodes", type=at_least(1), default=20,
                    help="at most this many episode sections (the summary covers every episode; default 20)")
    ap.add_argument("--baseline", default="st", help="evaluate results: the agent the paired differences subtract")
    a = ap.parse_args(argv)

    recordings = [p for p in a.inputs if is_recording(p)]
    if recordings and len(a.inputs) > 1:
        ap.error("give one recording, or one or more evaluate --json files (not both, not several recordings)")
    out = a.out or a.inputs[0].with_suffix(".html")
    png_dir = None if a.png_dir is None else Path(a.png_dir) if a.png_dir else out.with_name(out.stem + "_figures")

    from .errors import ReportInputError
    try:
        if recordings:
            from .recording import load_run
            from .report import recording_report
            run = load_run(recordings[0])
            report = recording_report(run, a.ticks, a.tick_count, a.episodes, a.max_episodes)
        else:
            from .evaluation_json import load_evaluations
            from .report import evaluation_report
            report = evaluation_report(load_evaluations(a.inputs), a.baseline)
    except ReportInputError as exc:
        print(f"merge_report: {exc}", file=sys.stderr)
        return 2
    written = write_report(report, out, png_dir)
    figures = len(report.figures())
    print(f"wrote {out} ({out.stat().st_size / 1e3:.0f} kB, {len(report.sections)} sections, {figures} figures)"
          + (f"; {len(written) - 1} PNGs in {png_dir}" if png_dir is not None else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
