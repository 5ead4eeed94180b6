#!/usr/bin/env bash
# One hour of simulated walking through FG-IKD, with resident memory sampled every minute of
# sequence time and the update-time distribution per ten minutes (docs/robustness.md "Soak").
#
#   scripts/run_soak.sh [OUT_DIR] [PRESET] [SCENARIO] [SEED] [DURATION_S]
#   # defaults: out/soak FG-IKD slippery 7901 3600
#
# Simulates the sequence once (cached in OUT_DIR/seq, re-made when the simulator or the command
# changes: scripts/sim_cache.sh), then runs vikd_soak, which prints the two tables and exits 1
# when memory grew by more than 5 % beyond the outputs the run keeps, or a later ten minutes had
# a p99 update time 1.25x the first ten minutes'. Environment: VIKD_BUILD_DIR (default build),
# VIKD_SKIP_BUILD=1 (use the binaries as they are).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/soak}
PRESET=${2:-FG-IKD}
SCENARIO=${3:-slippery}
SEED=${4:-7901}
DURATION=${5:-3600}
BUILD=${VIKD_BUILD_DIR:-build}
if [[ "${VIKD_SKIP_BUILD:-0}" != 1 ]]; then
  cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD" -j"$(nproc)" --target vikd_simulate vikd_soak
fi
source scripts/sim_cache.sh
mkdir -p "$OUT"
simulate_cached "$OUT/seq" "$BUILD/apps/vikd_simulate" --scenario="$SCENARIO" \
  --duration_s="$DURATION" --seed="$SEED" --camera=false
echo "== $PRESET on $OUT/seq ($SCENARIO, ${DURATION} s, seed $SEED); CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
"$BUILD/apps/vikd_soak" --sequence="$OUT/seq" --estimator="$PRESET" --out="$OUT/$PRESET"
