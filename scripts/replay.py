#!/usr/bin/env python3
"""Replay a recording, or check fresh nodes against it: the merge_check command (merge_launch.check) run from a
checkout. See --help."""
from merge_launch.check import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
