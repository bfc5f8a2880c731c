"""Compile the numba kernels (the ST planner's DP and QP, f-hat's prediction, Algorithm 1's rollout and terminal
checks, the policy's observation) into their on-disk cache: scripts/setup.sh runs this every time (2 s when cached),
so that the nodes of a fresh checkout load the kernels at start-up instead of compiling them while the bridge waits
for the graph (about 40 s on 2 cores). The nodes' own warm-up plans the same scene; this only moves the compiling to set-up time.

    python -m merge_offline.kernels
"""
from __future__ import annotations

import sys
import time


def compile_kernels() -> float:
    """Plan and decide the nodes' warm-up scene once; the seconds it took (compiling, or loading the cache)."""
    from merge_supervisor.algorithm1 import decide

    from merge_offline.agents import default_supervisor_config, make_agent, product_supervisor_config
    from merge_world.vehicle import load_vehicle_model
    from merge_world.observation import build_observation
    from merge_world.scenes import warmup_snapshot
    t0 = time.perf_counter()
    planner, vehicle = make_agent("st").planner, load_vehicle_model()   # the installed planner parameters
    for cfg in (default_supervisor_config(), product_supervisor_config()):   # the paper's checks, and the product's
        decide(warmup_snapshot(), lambda snap: 0.0, planner.plan, cfg, vehicle)
    build_observation(warmup_snapshot())
    return time.perf_counter() - t0


def main() -> int:
    print(f"kernels ready ({compile_kernels():.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
