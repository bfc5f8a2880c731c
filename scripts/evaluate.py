#!/usr/bin/env python3
"""Evaluate an agent over N in-process episodes; the merge_evaluate command (merge_offline.evaluate_cli) run from a checkout. See --help."""
from merge_offline.evaluate_cli import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
