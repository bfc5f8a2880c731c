#!/usr/bin/env python3
"""Reproduce the paper's Tables I-III; the merge_reproduce_paper command (merge_offline.paper_tables) run from a checkout. See --help."""
from merge_offline.paper_tables import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
