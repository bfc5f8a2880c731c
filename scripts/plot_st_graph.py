#!/usr/bin/env python3
"""Draw the S-T graph of one planning instance; the merge_plot_st_graph command (merge_offline.plot_st_graph) run from a checkout. See --help."""
from merge_offline.plot_st_graph import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
