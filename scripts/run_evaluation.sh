#!/usr/bin/env bash
# Accuracy tables of docs/RESULTS.md (the layout of the paper's Table 2): FG-IK and FG-IKD on
# held-out simulated sequences (seeds never used for training, see docs/learning.md), one per
# terrain, 120 s each, 5 m RPE; and a 10-minute proprioceptive mine run with 10 m RPE.
# Usage: bash scripts/run_evaluation.sh [OUT] (default out/evaluation).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/sim_cache.sh
BUILD_DIR=${VIKD_BUILD_DIR:-build}
OUT=${1:-out/evaluation}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
mkdir -p "$OUT/sequences"
SEQS=()
seed=7001
for scenario in flat slippery soft obstacle; do
  dir="$OUT/sequences/${scenario}_120s_seed$seed"
  simulate_cached "$dir" "$BUILD_DIR"/apps/vikd_simulate --scenario=$scenario --duration_s=120 \
      --seed=$seed
  SEQS+=("$dir")
  seed=$((seed + 1))
done
MINE="$OUT/sequences/mine_600s_seed7005"
simulate_cached "$MINE" "$BUILD_DIR"/apps/vikd_simulate --scenario=mine --duration_s=600 --seed=7005
ESTIMATORS=${VIKD_ESTIMATORS:-FG-IK,FG-IKD}
(IFS=,; "$BUILD_DIR"/apps/vikd_run --sequence="${SEQS[*]}" --estimators="$ESTIMATORS" \
    --out="$OUT/terrain" --rpe_delta_m=5)
"$BUILD_DIR"/apps/vikd_run --sequence="$MINE" --estimators="$ESTIMATORS" --out="$OUT/mine" \
    --rpe_delta_m=10
echo "Tables: $OUT/terrain/summary.md, $OUT/mine/summary.md"
