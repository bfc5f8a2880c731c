#!/usr/bin/env python3
"""The stack's benchmarks in one run (planning, episodes/s, graph tick, recording, scaling, training): the
merge_bench command (merge_offline.bench) run from a checkout. See --help."""
from merge_offline.bench import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
