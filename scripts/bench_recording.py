#!/usr/bin/env python3
"""What recording costs the graph, paired episodes with the recorder on and paused: the merge_bench_recording
command (merge_launch.bench_recording) run from a checkout. See --help."""
from merge_launch.bench_recording import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
