#!/usr/bin/env python3
"""The combined agent's jerk by rule; the merge_combined_breakdown command (merge_offline.combined_breakdown) run from a checkout. See --help."""
from merge_offline.combined_breakdown import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
