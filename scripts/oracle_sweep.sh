#!/usr/bin/env bash
# How accurate must the learned displacement be? The estimator fed the true displacement plus a
# Gauss-Markov error of chosen size and correlation time, over a grid of accuracies and weights
# (docs/learning.md §18). No network quality enters: the oracle replaces its output.
#
#   bash scripts/oracle_sweep.sh --out DIR --base CONFIG.yaml [--seeds FIRST-LAST]
#        [--scenarios flat,slippery,soft,obstacle] [--sim_args "FLAGS"] [--mine_seed N]
#        [--sigma SX,SY,SZ] [--tau S] [--levels 1,2,4,8,16] [--weights 45,720,2880]
#        [--filter] [--jobs N]
#
# Level L divides the reference per-window error --sigma (default 0.044,0.046,0.0148 m, the
# C24 network's RMSE on the estimator's own windows) by L; the injected error is Gauss-Markov
# with correlation time --tau (default 1.13 s, C24's) and the claimed σ equals its stationary σ.
# Weight W is the variance inflation of every displacement factor (`displacement_overlap_
# inflation_xyz`, and `filter_displacement_inflation` for the filter). Each grid point is a
# config file DIR/cfg/sL_wW.yaml: the --base file plus the oracle keys. FG-IK, FG-IKD (base) and
# FG-IKD per grid point run through scripts/run_multiseed.sh (its per-sequence table and
# geometric means); with --filter, EKF-IK, EKF-IKD (base) and EKF-IKD per grid point run on the
# same cached sequences, summarized by scripts/ratio_table.py against EKF-IK.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${VIKD_PYTHON:-/usr/bin/python3}
OUT="" BASE="" SEEDS=6101-6105 SCENARIOS=flat,slippery,soft,obstacle SIM_ARGS=${VIKD_SIM_ARGS:-}
MINE_SEED="" SIGMA=0.044,0.046,0.0148 TAU=1.13 LEVELS=1,2,4,8,16 WEIGHTS=45,720,2880
FILTER=0 JOBS=$(nproc)
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --base) BASE=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --scenarios) SCENARIOS=$2; shift 2 ;;
    --sim_args) SIM_ARGS=$2; shift 2 ;;
    --mine_seed) MINE_SEED=$2; shift 2 ;;
    --sigma) SIGMA=$2; shift 2 ;;
    --tau) TAU=$2; shift 2 ;;
    --levels) LEVELS=$2; shift 2 ;;
    --weights) WEIGHTS=$2; shift 2 ;;
    --filter) FILTER=1; shift ;;
    --jobs) JOBS=$2; shift 2 ;;
    -h|--help) sed -n 2,19p "$0"; exit 0 ;;
    *) echo "oracle_sweep.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ -z "$OUT" ] || [ -z "$BASE" ]; then
  echo "oracle_sweep.sh: --out and --base are required" >&2
  exit 2
fi
[ -f "$BASE" ] || { echo "oracle_sweep.sh: no config file $BASE" >&2; exit 2; }
IFS=, read -r SX SY SZ <<<"$SIGMA"
mkdir -p "$OUT/cfg"
VARIANTS=()
NAMES=()
IFS=, read -r -a LEVEL_ARR <<<"$LEVELS"
IFS=, read -r -a WEIGHT_ARR <<<"$WEIGHTS"
for level in "${LEVEL_ARR[@]}"; do
  for weight in "${WEIGHT_ARR[@]}"; do
    name="s${level}_w${weight}"
    cfg="$OUT/cfg/$name.yaml"
    # The base file without the keys the grid sets, then the grid point's keys.
    grep -v -E '^(displacement_oracle|displacement_overlap_inflation|filter_displacement_inflation)' \
      "$BASE" >"$cfg"
    awk -v sx="$SX" -v sy="$SY" -v sz="$SZ" -v l="$level" -v w="$weight" -v tau="$TAU" 'BEGIN {
      s = sprintf("[%.6g, %.6g, %.6g]", sx / l, sy / l, sz / l)
      printf "\n# oracle_sweep.sh grid point: accuracy level %s, weight %s\n", l, w
      print "displacement_oracle: true"
      print "displacement_oracle_correlated_sigma_m: " s
      print "displacement_oracle_correlation_s: " tau
      print "displacement_oracle_sigma_xyz_m: " s
      printf "displacement_overlap_inflation_xyz: [%s, %s, %s]\n", w, w, w
      print "filter_displacement_inflation: " w
    }' >>"$cfg"
    VARIANTS+=(--variant "$name=$cfg")
    NAMES+=("$name")
  done
done

bash scripts/run_multiseed.sh --out "$OUT/fg" --seeds "$SEEDS" --scenarios "$SCENARIOS" \
  --config "$BASE" --sim_args "$SIM_ARGS" ${MINE_SEED:+--mine_seed "$MINE_SEED"} \
  --jobs "$JOBS" "${VARIANTS[@]}"

[ "$FILTER" = 1 ] || exit 0
BIN="$OUT/fg/bin"
mkdir -p "$OUT/ekf"
export BIN OUT BASE
export NAME_LIST="${NAMES[*]}"
find "$OUT/fg/seq" -mindepth 1 -maxdepth 1 -type d -printf '%f\n' | sort |
  xargs -P "$JOBS" -I{} bash -c '
  name={}
  delta=5; case "$name" in mine_*) delta=10 ;; esac
  run() {  # run PRESETS OUTDIR CONFIG
    "$BIN"/vikd_run --sequence="$OUT/fg/seq/$name" --estimators="$1" --out="$2" --plots=false \
      --rpe_delta_m=$delta --config="$3" >"$2.log" 2>&1 || echo "FAILED: $2 (see $2.log)"
  }
  run EKF-IK,EKF-IKD "$OUT/ekf/$name" "$BASE"
  for v in $NAME_LIST; do run EKF-IKD "$OUT/ekf/$name@$v" "$OUT/cfg/$v.yaml"; done'
columns=(":EKF-IKD")
for v in "${NAMES[@]}"; do columns+=("$v:EKF-IKD"); done
"$PY" scripts/ratio_table.py "$OUT/ekf" ":EKF-IK" "${columns[@]}"
