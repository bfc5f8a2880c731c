#!/usr/bin/env python3
"""Imposed braking against time to merge and jerk, paper vs courteous; the merge_courtesy_tradeoff command
(merge_offline.courtesy_tradeoff) run from a checkout. See --help."""
from merge_offline.courtesy_tradeoff import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
