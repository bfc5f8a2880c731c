#!/usr/bin/env python3
"""Where a tick's time goes, side by side with an earlier revision: merge_bench_speed (merge_offline.bench_speed)
run from a checkout. See --help."""
from merge_offline.bench_speed import main

if __name__ == "__main__":
    raise SystemExit(main())
