#!/usr/bin/env python3
"""Fault injection over the full graph, the standard scenarios checked: the merge_faults command
(merge_launch.fault_scenarios) run from a checkout. See --help."""
from merge_launch.fault_scenarios import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
