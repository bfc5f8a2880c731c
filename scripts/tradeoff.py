#!/usr/bin/env python3
"""An extension of the paper (courtesy, liveness, the traffic switch) against the paper, per traffic model: the merge_tradeoff command
(merge_offline.tradeoff) run from a checkout. See --help."""
from merge_offline.tradeoff import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
