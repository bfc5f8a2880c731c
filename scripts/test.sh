#!/usr/bin/env bash
# The tests: set up (idempotent), then pytest. Quick by default; --full adds the long checks (marked slow).
#   scripts/test.sh [--full] [extra pytest args]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
marker=(-m "not slow")
if [ "${1:-}" = "--full" ]; then marker=(); shift; fi

cd "$ROOT"
exec python -m pytest "${marker[@]}" "$@"
