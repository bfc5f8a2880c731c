#!/usr/bin/env python3
"""What the live view costs the lockstep graph (merge_bench_live_view, merge_offline.bench_live_view) run from a
checkout. See --help."""
from merge_offline.bench_live_view import main

if __name__ == "__main__":
    raise SystemExit(main())
