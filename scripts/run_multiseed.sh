#!/usr/bin/env bash
# FG-IKD against FG-IK over several seeds per scenario (docs/RESULTS.md, "Several seeds per
# scenario"): validation seeds 8101-8117, never used for training nor for the held-out test
# table. Three 120 s sequences each of flat, slippery, soft and obstacle, two 200 s and one 600 s
# mine run; 5 m RPE (10 m on the mine). Two runs at a time; about 30 minutes on 2 cores.
# Prints the per-sequence table and the geometric mean over seeds of FG-IKD / FG-IK − 1.
# Usage: bash scripts/run_multiseed.sh [OUT] [CONFIG.yaml]   (default out/multiseed)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${VIKD_BUILD_DIR:-build}
OUT=${1:-out/multiseed}
CONFIG=${2:-}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
SEQS=(flat:8101:120 slippery:8102:120 soft:8103:120 obstacle:8104:120 mine:8105:200
      flat:8106:120 slippery:8107:120 soft:8108:120 obstacle:8109:120
      flat:8111:120 slippery:8112:120 soft:8113:120 obstacle:8114:120
      mine:8116:200 mine:8117:600)
mkdir -p "$OUT/seq" "$OUT/runs"
export BUILD_DIR OUT CONFIG
printf '%s\n' "${SEQS[@]}" | xargs -P "$(nproc)" -I{} bash -c '
  IFS=: read -r scenario seed duration <<<"{}"
  name=${scenario}_${seed}
  seq="$OUT/seq/$name"
  [ -f "$seq/imu.csv" ] || "$BUILD_DIR"/apps/vikd_simulate --scenario=$scenario \
      --duration_s=$duration --seed=$seed --out="$seq" >/dev/null
  delta=5; [ "$scenario" = mine ] && delta=10
  args=(--sequence="$seq" --estimators=FG-IK,FG-IKD --out="$OUT/runs/$name" --plots=false
        --rpe_delta_m=$delta)
  [ -n "$CONFIG" ] && args+=(--config="$CONFIG")
  "$BUILD_DIR"/apps/vikd_run "${args[@]}" >"$OUT/runs/$name.log" 2>&1 || echo "FAILED: $name"'
/usr/bin/python3 - "$OUT" <<'PY'
import glob, json, math, os, sys
out = sys.argv[1]
rows, by_scenario = [], {}
for d in sorted(glob.glob(f"{out}/runs/*/")):
    name = os.path.basename(d.rstrip("/"))
    m = {}
    for preset in ("FG-IK", "FG-IKD"):
        f = glob.glob(f"{d}/*/{preset}/metrics.json")
        if f:
            j = json.load(open(f[0]))
            m[preset] = (j["ape"]["rmse"], j["rpe"]["rmse"])
    if len(m) < 2:
        continue
    (a0, r0), (a1, r1) = m["FG-IK"], m["FG-IKD"]
    rows.append((name, a0, r0, a1, r1))
    by_scenario.setdefault(name.split("_")[0], []).append((a1 / a0, r1 / r0))
print("| sequence | FG-IK APE | FG-IK RPE | FG-IKD APE | FG-IKD RPE | APE change | RPE change |")
print("|---|---|---|---|---|---|---|")
for name, a0, r0, a1, r1 in rows:
    print(f"| {name} | {a0:.3f} | {r0:.3f} | {a1:.3f} | {r1:.3f} | {a1 / a0 - 1:+.0%} | {r1 / r0 - 1:+.0%} |")
print()
print("| scenario | seeds | APE change (geometric mean) | RPE change (geometric mean) |")
print("|---|---|---|---|")
for s, v in sorted(by_scenario.items()):
    g = lambda xs: math.exp(sum(math.log(x) for x in xs) / len(xs)) - 1
    print(f"| {s} | {len(v)} | {g([x[0] for x in v]):+.0%} | {g([x[1] for x in v]):+.0%} |")
PY
