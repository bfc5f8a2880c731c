#!/usr/bin/env python3
"""Ship the best trained seed per traffic model; the merge_select_models command (merge_offline.selection) run from a checkout. See --help."""
from merge_offline.selection import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
