#!/usr/bin/env bash
# The paper's Table 1 (filters) and Table 2 (factor graphs) on our terrains, on held-out seeds
# (docs/RESULTS.md "Table 1 on our terrains").
#
#   bash scripts/paper_tables.sh [--out DIR] [--scenarios flat,slippery,soft,obstacle]
#        [--seeds FIRST-LAST] [--duration_s 120] [--config FILE] [--jobs N] [--model FILE.onnx]
#        [--icub] [--sim_args "VIKD_SIMULATE FLAGS"]
#
# Seeds: scenario k (0-based, in the order given) uses seed + 100·k for every seed in
# FIRST..LAST. Each sequence is simulated once (cached under DIR/seq, keyed on the simulator
# binary and command, scripts/sim_cache.sh) and run through EKF-ID, EKF-IK, EKF-IKD, FG-IK and
# FG-IKD by one vikd_run with --jobs N. --icub adds EKF-IK and FG-IK on the real iCub
# recordings in ../shared/data (with data/config/icub_walking.yaml). Prints the per-sequence
# rows, the per-terrain table next to the paper's numbers, the targets, and the filters' NEES
# (scripts/paper_tables.py). --sim_args (default: $VIKD_SIM_ARGS, else none) adds vikd_simulate
# flags to every sequence, e.g. --sim_args "--board_slip_rate_hz=1" (docs/simulator.md "Board
# slips"); they are part of the cache key.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${VIKD_BUILD_DIR:-build}
PY=${VIKD_PYTHON:-/usr/bin/python3}
OUT=out/paper_tables
SCENARIOS=flat,slippery,soft,obstacle
SEEDS=4101-4103
DURATION=120
CONFIG=""
MODEL=""
ICUB=0
SIM_ARGS=${VIKD_SIM_ARGS:-}
JOBS=$(nproc)
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --scenarios) SCENARIOS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --duration_s) DURATION=$2; shift 2 ;;
    --config) CONFIG=$(realpath "$2"); shift 2 ;;
    --model) MODEL=$(realpath "$2"); shift 2 ;;
    --jobs) JOBS=$2; shift 2 ;;
    --icub) ICUB=1; shift ;;
    --sim_args) SIM_ARGS=$2; shift 2 ;;
    -h|--help) sed -n 2,18p "$0"; exit 0 ;;
    *) echo "paper_tables.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
FIRST=${SEEDS%-*}
LAST=${SEEDS#*-}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
mkdir -p "$OUT/bin" "$OUT/seq"
cp "$BUILD_DIR/apps/vikd_run" "$BUILD_DIR/apps/vikd_simulate" "$OUT/bin/"
BIN="$OUT/bin"

# Simulate (in parallel, cached).
LIST=()
k=0
IFS=, read -r -a SCEN_ARR <<<"$SCENARIOS"
for scenario in "${SCEN_ARR[@]}"; do
  for seed in $(seq "$FIRST" "$LAST"); do LIST+=("$scenario:$((seed + 100 * k))"); done
  k=$((k + 1))
done
export BIN OUT DURATION SIM_ARGS
printf '%s\n' "${LIST[@]}" | xargs -P "$JOBS" -I{} bash -c '
  source scripts/sim_cache.sh
  IFS=: read -r scenario seed <<<"{}"
  read -r -a sim_args <<<"$SIM_ARGS"
  simulate_cached "$OUT/seq/${scenario}_${seed}" "$BIN"/vikd_simulate --scenario=$scenario \
      --duration_s=$DURATION --seed=$seed --camera=false ${sim_args[@]+"${sim_args[@]}"}'
SEQS=$(printf "$OUT/seq/%s," $(printf '%s\n' "${LIST[@]}" | tr : _))
SEQS=${SEQS%,}

ARGS=(--sequence="$SEQS" --estimators=EKF-ID,EKF-IK,EKF-IKD,FG-IK,FG-IKD --out="$OUT/runs"
      --plots=false --rpe_delta_m=5 --jobs="$JOBS")
[ -n "$CONFIG" ] && ARGS+=(--config="$CONFIG")
[ -n "$MODEL" ] && ARGS+=(--model="$MODEL")
"$BIN"/vikd_run "${ARGS[@]}" >"$OUT/runs.log" 2>&1 || echo "paper_tables.sh: some runs failed (see $OUT/runs.log)"

if [ "$ICUB" = 1 ]; then
  ICUB_SEQS=$(ls -d ../shared/data/icub_walking* 2>/dev/null | paste -sd, || true)
  if [ -n "$ICUB_SEQS" ]; then
    "$BIN"/vikd_run --sequence="$ICUB_SEQS" --estimators=EKF-IK,FG-IK --out="$OUT/icub" \
        --plots=false --config=data/config/icub_walking.yaml --rpe_delta_m=1 --jobs="$JOBS" \
        >"$OUT/icub.log" 2>&1 ||
      echo "paper_tables.sh: iCub runs failed (see $OUT/icub.log)"
  else
    echo "paper_tables.sh: ../shared/data/icub_walking* not found; iCub rows skipped"
  fi
fi
"$PY" scripts/paper_tables.py "$OUT" --expected "$(printf '%s\n' "${LIST[@]}" | tr : _ | paste -sd,)"
