"""Recover what is readable of a truncated or corrupt MCAP recording (e.g. after the recorder was killed with -9)
into a new, valid, indexed file.

    python scripts/repair_mcap.py IN.mcap OUT.mcap

Reads IN record by record with mcap's streaming reader (CRCs checked) and stops at the first record that is
missing, truncated or corrupt: every complete chunk before it is kept (the chunk in progress at a kill -9 is lost;
the recorder writes a chunk at least every flush_period s). Schemas, channels, messages and metadata are written
to OUT with zstd chunks, a summary and a footer. Prints how many messages and chunks were recovered; exit code 0
when at least one message was recovered, 1 when none was, 2 when IN is not an MCAP file at all.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .mcap_io import format_ns, scan, write_recording


def repair(src: Path, dst: Path) -> dict:
    rec = scan(src)
    if src.resolve() == dst.resolve():
        raise SystemExit("repair_mcap: OUT must differ from IN")
    write_recording(rec, dst, library="merge_recorder/repair_mcap", metadata={"repair": {
        "source": str(src), "source_bytes": str(rec.size), "readable_bytes": str(rec.error_offset),
        "stopped_at": rec.error or "end of file", "messages": str(len(rec.messages)), "chunks": str(rec.chunks),
        "source_complete": str(rec.complete).lower()}})
    return {"rec": rec}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("input", type=Path)
    ap.add_argument("output", type=Path)
    a = ap.parse_args(argv)
    if not a.input.is_file():
        print(f"repair_mcap: {a.input}: no such file", file=sys.stderr)
        return 2
    rec = repair(a.input, a.output)["rec"]
    if not rec.schemas and not rec.messages and rec.error and rec.error_offset == 0:
        print(f"repair_mcap: {a.input} is not an MCAP file ({rec.error})", file=sys.stderr)
        a.output.unlink(missing_ok=True)
        return 2
    state = "complete file (nothing was lost)" if rec.complete else \
        f"stopped at byte {rec.error_offset} of {rec.size}: {rec.error}"
    counts = rec.counts()
    print(f"recovered {len(rec.messages)} messages in {rec.chunks} chunks on {len(counts)} topics "
          f"({len(rec.metadata)} metadata records) from {a.input}; {state}")
    if rec.messages:
        print(f"log time {format_ns(rec.messages[0].log_time)} .. {format_ns(rec.messages[-1].log_time)}")
    for topic, n in sorted(counts.items()):
        print(f"  {topic:32s} {n}")
    print(f"wrote {a.output}")
    return 0 if rec.messages else 1


if __name__ == "__main__":
    sys.exit(main())
