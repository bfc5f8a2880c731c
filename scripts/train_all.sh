#!/usr/bin/env bash
# Train the shipped DDPG policies one run at a time (the machine is shared: never two trainings at once):
# seed 0 for every traffic model (heavy first), then seed 1, then seed 2. After each run the best finished seed of
# that traffic model is copied into models/<traffic>/ (scripts/select_models.py).
#
#   nohup scripts/train_all.sh > runs/train/train_all.log 2>&1 &
#   STEPS=75000 SEEDS="0 1 2" TRAFFICS="heavy medium moderate low fast" scripts/train_all.sh
#
# The recipe of the shipped weights (5x the paper's time penalty, 150k steps; docs/training.md, "The shipped weights"):
#   RUNS=runs/train/w2_0.1-150k STEPS=150000 TRAIN_ARGS="--reward_per_step 0.1" SELECT_ARGS=--new-recipe \
#     nohup scripts/train_all.sh > runs/train/train_all.log 2>&1 &
#
# A run whose run_summary.json already records STEPS steps is skipped; an unfinished one is restarted from scratch
# (runs are seeded, so this reproduces it). Per-run logs: $RUNS/logs/<traffic>-ddpg-s<seed>.log.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
# the per-run logs are for tailing: keep the training bar in them (redrawn every 30 s off a terminal,
# merge_world.progress); MERGE_PROGRESS=0 drops it
export MERGE_PROGRESS="${MERGE_PROGRESS:-1}"

STEPS="${STEPS:-75000}"
SEEDS="${SEEDS:-0 1 2}"
TRAFFICS="${TRAFFICS:-heavy medium moderate low fast}"
ALGO="${ALGO:-ddpg}"
RUNS="${RUNS:-runs/train}"
TRAIN_ARGS="${TRAIN_ARGS:-}"
SELECT_ARGS="${SELECT_ARGS:-}"
mkdir -p "$RUNS/logs"

exec 9>runs/train/.train_all.lock
if ! flock -n 9; then
  echo "[train_all] another train_all.sh holds runs/train/.train_all.lock; exiting" >&2
  exit 1
fi

echo "[train_all] $(date -u +%FT%TZ) pid $$: steps $STEPS, seeds $SEEDS, traffic $TRAFFICS, algorithm $ALGO," \
  "runs $RUNS, train.py args '$TRAIN_ARGS'"
for seed in $SEEDS; do
  for traffic in $TRAFFICS; do
    name="$traffic-$ALGO-s$seed"
    run="$RUNS/$name"
    if [ -f "$run/run_summary.json" ] && python - "$run/run_summary.json" "$STEPS" <<'PY'
import json, sys
sys.exit(0 if json.load(open(sys.argv[1])).get("steps") == int(sys.argv[2]) else 1)
PY
    then
      echo "[train_all] $name: already trained for $STEPS steps, skipped"
    else
      echo "[train_all] $(date -u +%FT%TZ) $name: training ($STEPS steps), log $RUNS/logs/$name.log"
      start=$(date +%s)
      # shellcheck disable=SC2086
      if python scripts/train.py --algorithm "$ALGO" --traffic "$traffic" --seed "$seed" --total_steps "$STEPS" \
          --output_dir "$RUNS/$name" $TRAIN_ARGS > "$RUNS/logs/$name.log" 2>&1; then
        echo "[train_all] $(date -u +%FT%TZ) $name: done in $(( $(date +%s) - start )) s"
      else
        echo "[train_all] $(date -u +%FT%TZ) $name: FAILED (exit $?), see $RUNS/logs/$name.log"
        continue
      fi
    fi
    # shellcheck disable=SC2086
    python scripts/select_models.py --runs "$RUNS" --algorithm "$ALGO" --traffic "$traffic" $SELECT_ARGS \
      || echo "[train_all] select failed"
  done
done
echo "[train_all] $(date -u +%FT%TZ) all runs finished"
