#!/usr/bin/env python3
"""Time the ST planner on recorded instances; the merge_bench_st command (merge_offline.bench_st) run from a checkout. See --help."""
from merge_offline.bench_st import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
