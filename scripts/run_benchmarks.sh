#!/usr/bin/env bash
# Smoother benchmark of docs/RESULTS.md: FG-IK at 20 and 40 Hz nodes and FG-IKD at 20 Hz on the
# 120 s simulated flat sequence (seed 42), single thread, with the runner's own timing and the
# peak memory from /usr/bin/time. Prints one table; per-run metrics stay in $OUT.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${VIKD_BUILD_DIR:-build}
OUT=${VIKD_BENCH_OUT:-out/bench}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
SEQ="$OUT/flat_120s_seed42"
if [ ! -f "$SEQ/imu.csv" ]; then
  "$BUILD_DIR"/apps/vikd_simulate --scenario=flat --duration_s=120 --seed=42 --out="$SEQ" >/dev/null
fi
run() {  # name preset [config]
  local name=$1 preset=$2 cfg=${3:-}
  local args=(--sequence="$SEQ" --estimators="$preset" --out="$OUT/$name" --plots=false)
  [ -n "$cfg" ] && args+=(--config="$cfg")
  /usr/bin/time -v "$BUILD_DIR"/apps/vikd_run "${args[@]}" >/dev/null 2>"$OUT/$name.time"
}
mkdir -p "$OUT"
run fg_ik_20hz FG-IK
run fg_ik_40hz FG-IK data/config/fg_ik_40hz.yaml
run fg_ikd_20hz FG-IKD
/usr/bin/python3 - "$OUT" <<'PY'
import json, re, sys, glob
out = sys.argv[1]
print("| run | nodes | update ms p50 / p90 / p99 / max | solve ms p50 | marg. ms p50 | RTF | peak RSS [MB] | APE [m] |")
print("|---|---|---|---|---|---|---|---|")
for name in ["fg_ik_20hz", "fg_ik_40hz", "fg_ikd_20hz"]:
    m = json.load(open(glob.glob(f"{out}/{name}/*/*/metrics.json")[0]))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", open(f"{out}/{name}.time").read()).group(1))
    u, t = m["update_ms"], m["timing"]
    print(f"| {name} | {m['nodes']} | {u['median']:.2f} / {u['p90']:.2f} / {u['p99']:.2f} / {u['max']:.2f} | "
          f"{t['solve_ms_median']:.2f} | {t['marginalize_ms_median']:.2f} | {m['realtime_factor']:.1f} | "
          f"{rss / 1024:.0f} | {m['ape']['rmse']:.3f} |")
PY
