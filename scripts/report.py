#!/usr/bin/env python3
"""A run report in one HTML file from a recording or evaluate --json results; the merge_report command (merge_report.cli) run from a checkout. See --help."""
from merge_report.cli import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
