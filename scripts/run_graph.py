#!/usr/bin/env python3
"""Run the merge node graph: the merge_run command (merge_launch.run) run from a checkout. See --help."""
from merge_launch.run import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
