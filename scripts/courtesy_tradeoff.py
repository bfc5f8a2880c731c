#!/usr/bin/env python3
"""Imposed braking against time to merge and jerk, paper vs courteous: merge_tradeoff --extension courtesy
(merge_offline.tradeoff) run from a checkout. See --help."""
from merge_offline.tradeoff import courtesy_main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(courtesy_main())
