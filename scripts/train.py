#!/usr/bin/env python3
"""Train the DDPG merge policy and export its artefact; the merge_train command (merge_offline.train_cli) run from a checkout. See --help."""
from merge_offline.train_cli import main

if __name__ == "__main__":   # not when a worker process (forkserver, spawn) imports this file as __mp_main__
    raise SystemExit(main())
