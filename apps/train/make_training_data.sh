#!/usr/bin/env bash
# Generates the simulated training data of the shipped displacement model (docs/learning.md).
#
#   apps/train/make_training_data.sh [BUILD_DIR] [OUT_DIR] [SEQUENCES_PER_SCENARIO] [DURATION_S]
#
# Defaults: BUILD_DIR=build, OUT_DIR=out/train_data, 10 sequences per scenario, 120 s each.
# Scenarios flat, slippery, soft, obstacle (not mine: it stays unseen for the evaluation).
#   train/val: seeds 100*s + 1 .. 100*s + N     -> OUT_DIR/raw/<scenario>_<seed>, export/
#   test:      seeds 9000 + 100*s + {1, 2}      -> OUT_DIR/raw_test/..., export_test/
# with s = 1..4 the scenario index. Every sequence has its own seed: vikd_simulate draws the
# same motion commands for the same seed in every scenario, so shared seeds would put the same
# path in train and val/test.
# Sequences are simulated without the camera (features are not used for training), then
# exported with vikd_export_windows (IMU + ground truth in the IMU frame, samples.npy).
# VIKD_SIMULATE / VIKD_EXPORT_WINDOWS override the tool paths. VIKD_SIM_ARGS adds vikd_simulate
# flags to every sequence (split on whitespace; default none, which gives the shipped recipe),
# e.g. VIKD_SIM_ARGS="--step_frequency_base_spread_hz=0 --step_frequency_wander_hz=0".
set -euo pipefail
build="${1:-build}"
out="${2:-out/train_data}"
per="${3:-10}"
duration="${4:-120}"
sim="${VIKD_SIMULATE:-$build/apps/vikd_simulate}"
exporter="${VIKD_EXPORT_WINDOWS:-$build/apps/vikd_export_windows}"
for tool in "$sim" "$exporter"; do
  [[ -x "$tool" ]] || { echo "missing $tool (build it first)" >&2; exit 1; }
done
read -r -a sim_args <<<"${VIKD_SIM_ARGS:-}"
mkdir -p "$out/raw" "$out/raw_test"
s=0
for scenario in flat slippery soft obstacle; do
  s=$((s + 1))
  for seed in $(seq $((100 * s + 1)) $((100 * s + per))); do
    "$sim" --scenario="$scenario" --duration_s="$duration" --seed="$seed" --camera=false \
      ${sim_args[@]+"${sim_args[@]}"} --overwrite --out="$out/raw/${scenario}_${seed}" | tail -1
  done
  for seed in $((9000 + 100 * s + 1)) $((9000 + 100 * s + 2)); do
    "$sim" --scenario="$scenario" --duration_s="$duration" --seed="$seed" --camera=false \
      ${sim_args[@]+"${sim_args[@]}"} --overwrite --out="$out/raw_test/${scenario}_${seed}" | tail -1
  done
done
"$exporter" --sequence="$out/raw" --out="$out/export"
"$exporter" --sequence="$out/raw_test" --out="$out/export_test"
echo "training data in $out/export, held-out test data in $out/export_test"
