#!/usr/bin/env python3
"""The bridge alone, in-process and in lockstep over DDS: the merge_bench_bridge command
(merge_launch.bench_bridge) run from a checkout. See --help."""
from merge_launch.bench_bridge import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
