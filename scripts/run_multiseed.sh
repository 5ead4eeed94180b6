#!/usr/bin/env bash
# FG-IKD against FG-IK over many freshly simulated seeds (docs/RESULTS.md, docs/learning.md §13).
#
#   bash scripts/run_multiseed.sh [--out DIR] [--scenarios flat,slippery,soft,obstacle]
#        [--seeds FIRST-LAST] [--duration_s 120] [--config FILE] [--variant NAME=FILE ...]
#        [--mine_seed N --mine_duration_s 600] [--model FILE.onnx] [--jobs N]
#        [--sim_args "VIKD_SIMULATE FLAGS"]
#
# Seeds: scenario k (0-based, in the order given) uses seed + 100·k for every seed in
# FIRST..LAST, so no two sequences share a motion plan (vikd_simulate draws the same commands
# for the same seed in every scenario). --mine_seed adds one mine run (10 m RPE).
# FG-IK runs with --config (if any); FG-IKD once with --config and once per --variant (a config
# file for the FG-IKD variant only, shown as a column). A run that fails is a row marked failed
# and counted in the table, never dropped silently. Sequences are cached under DIR/seq keyed on
# the simulator binary, so a rebuilt simulator regenerates them.
# --sim_args (default: $VIKD_SIM_ARGS, else none) adds vikd_simulate flags to every sequence,
# split on whitespace, e.g. --sim_args "--step_frequency_base_spread_hz=0
# --step_frequency_wander_hz=0"; they are part of the cache key, so changing them re-simulates.
# VIKD_BUILD_DIR (default build) holds the binaries; they are rebuilt first unless
# VIKD_SKIP_BUILD=1 (then the binaries there are used as they are).
# Prints the per-sequence table and the geometric means (scripts/multiseed_table.py).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${VIKD_BUILD_DIR:-build}
PY=${VIKD_PYTHON:-/usr/bin/python3}
OUT=out/multiseed
SCENARIOS=flat,slippery,soft,obstacle
SEEDS=6101-6105
DURATION=120
CONFIG=""
VARIANTS=()
MINE_SEED=""
MINE_DURATION=600
MODEL=""
JOBS=$(nproc)
SIM_ARGS=${VIKD_SIM_ARGS:-}
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --scenarios) SCENARIOS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --duration_s) DURATION=$2; shift 2 ;;
    --config) CONFIG=$2; shift 2 ;;
    --variant) VARIANTS+=("$2"); shift 2 ;;
    --mine_seed) MINE_SEED=$2; shift 2 ;;
    --mine_duration_s) MINE_DURATION=$2; shift 2 ;;
    --jobs) JOBS=$2; shift 2 ;;
    --model) MODEL=$(realpath "$2"); shift 2 ;;
    --sim_args) SIM_ARGS=$2; shift 2 ;;
    -h|--help) sed -n 2,21p "$0"; exit 0 ;;
    *) echo "run_multiseed.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
FIRST=${SEEDS%-*}
LAST=${SEEDS#*-}
if [ "${VIKD_SKIP_BUILD:-0}" != 1 ]; then
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
fi
SIM_KEY=$(sha1sum "$BUILD_DIR/apps/vikd_simulate" | cut -c1-12)
SIM_KEY+=${SIM_ARGS:+ $SIM_ARGS}  # the cache key: binary + extra flags (none: binary only)
# Run from a snapshot of the binaries, so that a rebuild during the sweep cannot mix versions.
mkdir -p "$OUT/bin"
cp "$BUILD_DIR/apps/vikd_run" "$BUILD_DIR/apps/vikd_simulate" "$OUT/bin/"
BIN="$OUT/bin"

JOBS_LIST=()
k=0
IFS=, read -r -a SCEN_ARR <<<"$SCENARIOS"
for scenario in "${SCEN_ARR[@]}"; do
  for seed in $(seq "$FIRST" "$LAST"); do
    JOBS_LIST+=("$scenario:$((seed + 100 * k)):$DURATION")
  done
  k=$((k + 1))
done
[ -n "$MINE_SEED" ] && JOBS_LIST+=("mine:$MINE_SEED:$MINE_DURATION")

mkdir -p "$OUT/seq" "$OUT/runs"
VARIANT_ARGS=""
for v in "${VARIANTS[@]+"${VARIANTS[@]}"}"; do VARIANT_ARGS+="$v;"; done
export BIN OUT CONFIG SIM_KEY SIM_ARGS VARIANT_ARGS MODEL
printf '%s\n' "${JOBS_LIST[@]}" | xargs -P "$JOBS" -I{} bash -c '
  IFS=: read -r scenario seed duration <<<"{}"
  name=${scenario}_${seed}
  seq="$OUT/seq/$name"
  if [ ! -f "$seq/imu.csv" ] || [ "$(cat "$seq/.simulator" 2>/dev/null)" != "$SIM_KEY" ]; then
    read -r -a sim_args <<<"$SIM_ARGS"
    "$BIN"/vikd_simulate --scenario=$scenario --duration_s=$duration --seed=$seed \
        --camera=false "${sim_args[@]}" --overwrite --out="$seq" >/dev/null && echo "$SIM_KEY" >"$seq/.simulator"
  fi
  delta=5; [ "$scenario" = mine ] && delta=10
  run() {  # run PRESETS OUTDIR [CONFIG]
    local args=(--sequence="$seq" --estimators="$1" --out="$2" --plots=false --rpe_delta_m=$delta)
    [ -n "${3:-}" ] && args+=(--config="$3")
    [ -n "$MODEL" ] && args+=(--model="$MODEL")
    "$BIN"/vikd_run "${args[@]}" >"$2.log" 2>&1 || echo "FAILED: $2 (see $2.log)"
  }
  run FG-IK,FG-IKD "$OUT/runs/$name" "$CONFIG"
  IFS=";" read -r -a vs <<<"$VARIANT_ARGS"
  for v in "${vs[@]}"; do
    [ -z "$v" ] && continue
    run FG-IKD "$OUT/runs/${name}@${v%%=*}" "${v#*=}"
  done'
"$PY" scripts/multiseed_table.py "$OUT" "$FIRST" "$LAST" "$SCENARIOS" ${MINE_SEED:+--mine "$MINE_SEED"}
