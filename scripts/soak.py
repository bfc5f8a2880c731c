#!/usr/bin/env python3
"""Soak test: many episodes through the full, recorded graph, memory, processes and shared memory watched: the
merge_soak command (merge_launch.soak) run from a checkout. See --help."""
from merge_launch.soak import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
