#!/usr/bin/env python3
"""Recompute a recording's episode metrics and compare them with the recorded results: the merge_recording_metrics command
(merge_recorder.recording_metrics) run from a checkout. See --help."""
from merge_recorder.recording_metrics import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
