#!/usr/bin/env bash
# The main job: set up (idempotent), then run the node graph for N lockstep episodes and print a summary.
#   scripts/run.sh [--traffic heavy] [--episodes 3] [--seed 0] [--agent NAME] [--json PATH]
# Without --agent it runs the product: Algorithm 1 with the liveness rule over the traffic-sensing switch
# (config/graph.yaml, agent product); --agent combined is the paper's.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
agent=(--agent product)
for arg in "$@"; do case "$arg" in --agent|--agent=*) agent=() ;; esac; done
exec python "$ROOT/scripts/run_graph.py" "${agent[@]}" "$@"
