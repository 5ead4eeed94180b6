#!/usr/bin/env bash
# Builds vikd_run of an earlier commit of this repository, for same-run speed comparisons
# (scripts/run_benchmarks.sh, VIKD_BENCH_BASELINE). The default commit, 10a44cd, is the code the
# speed issue measured: every update re-solved the whole window (no incremental solve) and
# marginalized with the per-factor products of that time.
#   bash scripts/build_baseline.sh [COMMIT] [DIR]     -> DIR/build/apps/vikd_run
set -euo pipefail
cd "$(dirname "$0")/.."
COMMIT=${1:-10a44cd}
DIR=${2:-out/baseline_$COMMIT}
if [ ! -d "$DIR/.git" ]; then
  git clone -q --no-checkout . "$DIR"
fi
git -C "$DIR" checkout -q --detach "$COMMIT"
cmake -S "$DIR" -B "$DIR/build" -DCMAKE_BUILD_TYPE=Release \
  -DVIKD_BUILD_TESTS=OFF -DVIKD_BUILD_BENCH=OFF >/dev/null
cmake --build "$DIR/build" -j"$(nproc)" --target vikd_run >/dev/null
echo "$DIR/build/apps/vikd_run"
