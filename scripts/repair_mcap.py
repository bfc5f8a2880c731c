#!/usr/bin/env python3
"""Recover what is readable of a truncated or corrupt MCAP recording into a new file: the merge_repair_mcap command
(merge_recorder.repair) run from a checkout. See --help."""
from merge_recorder.repair import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
