#!/usr/bin/env bash
# The main job: set up (idempotent), then run the node graph for N lockstep episodes and print a summary.
#   scripts/run.sh [--traffic heavy] [--episodes 3] [--seed 0] [--agent NAME] [--json PATH]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec python "$ROOT/scripts/run_graph.py" "$@"
