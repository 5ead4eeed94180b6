#!/usr/bin/env bash
# Sets up a fresh machine, builds vikd, and runs the paper's proprioceptive estimators on the
# shipped sample sequence (30 s of simulated slippery terrain), printing the summary table.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
BUILD_DIR=${VIKD_BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_inspect
SEQUENCE=data/sequences/slippery_30s
OUT=${VIKD_DEMO_OUT:-out/demo}
"$BUILD_DIR"/apps/vikd_inspect --sequence="$SEQUENCE"
ESTIMATORS=FG-IK,EKF-IK
if [ -f data/models/displacement.onnx ]; then ESTIMATORS=FG-IK,FG-IKD,EKF-IK,EKF-IKD; fi
# The sample walks 8.5 m: RPE over 2 m segments (5 m, the paper's, would give no pair).
"$BUILD_DIR"/apps/vikd_run --sequence="$SEQUENCE" --estimators="$ESTIMATORS" --out="$OUT" \
  --rpe_delta_m=2
echo "Trajectories, metrics and plots: $OUT/"
