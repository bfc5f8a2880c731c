#!/usr/bin/env python3
"""The robustness report (traffic and sensors the policies were not trained for): the merge_robustness command
(merge_offline.robustness) run from a checkout. See --help."""
from merge_offline.robustness import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
