#!/usr/bin/env python3
"""The paper's Figure 3: ST planner Pareto front; the merge_pareto_st command (merge_offline.pareto) run from a checkout. See --help."""
from merge_offline.pareto import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
