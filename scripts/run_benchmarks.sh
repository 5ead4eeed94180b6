#!/usr/bin/env bash
# Smoother benchmark of docs/RESULTS.md: FG-IK at 20 and 40 Hz nodes and FG-IKD at 20 and 40 Hz
# on the 120 s simulated flat sequence (seed 42), single thread, with the runner's own timing and
# the peak memory from /usr/bin/time. Each setting runs with the incremental solve (the default)
# and with the full re-solve of every update (*_full) for the ratio; FG-IKD at 40 Hz also without
# the shipped config's batched marginalization (*_nobatch); FG-IK and FG-IKD also with the Ceres
# backend.
# Every run is repeated VIKD_BENCH_REPEATS times (default 3), interleaved, and the table shows
# the run with the median real-time factor of each configuration (this machine is noisy).
# Per-run metrics stay in $OUT; VIKD_BENCH_TABLE_ONLY=1 prints the table of the last runs.
# VIKD_BENCH_BASELINE=PATH/vikd_run (scripts/build_baseline.sh builds one) adds rows *_base:
# that binary's FG-IK 20 Hz and FG-IKD 20 and 40 Hz, interleaved in the same repetitions, and
# the ratios of its median update to this code's.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/sim_cache.sh
BUILD_DIR=${VIKD_BUILD_DIR:-build}
OUT=${VIKD_BENCH_OUT:-out/bench}
REPEATS=${VIKD_BENCH_REPEATS:-3}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
SEQ="$OUT/flat_120s_seed42"
# Regenerated whenever the simulator changed (scripts/sim_cache.sh): the benchmark measures the
# sequence the current code produces.
simulate_cached "$SEQ" "$BUILD_DIR"/apps/vikd_simulate --scenario=flat --duration_s=120 --seed=42
mkdir -p "$OUT"
echo "solver_backend: ceres" >"$OUT/ceres_backend.yaml"
echo "solver_incremental: false" >"$OUT/full.yaml"
sed 's/^solver_incremental: true/solver_incremental: false/; s/^marginalize_batch_s: .*/marginalize_batch_s: 0/' \
  data/config/fg_ikd_40hz.yaml >"$OUT/fg_ikd_40hz_full.yaml"
sed 's/^marginalize_batch_s: .*/marginalize_batch_s: 0/' data/config/fg_ikd_40hz.yaml \
  >"$OUT/fg_ikd_40hz_nobatch.yaml"
cat data/config/fg_ik_40hz.yaml "$OUT/full.yaml" >"$OUT/fg_ik_40hz_full.yaml"
# An older binary may not know the solver keys: it gets the rate and lag keys only.
grep -E '^(node_rate_hz|displacement_rate_hz|lag_s):' data/config/fg_ikd_40hz.yaml \
  >"$OUT/fg_ikd_40hz_base.yaml"
BASELINE=${VIKD_BENCH_BASELINE:-}
[ -z "$BASELINE" ] || [ -x "$BASELINE" ] || { echo "VIKD_BENCH_BASELINE=$BASELINE is not executable" >&2; exit 1; }
run() {  # name preset [config] [binary]
  local name=$1 preset=$2 cfg=${3:-} bin=${4:-"$BUILD_DIR"/apps/vikd_run}
  local args=(--sequence="$SEQ" --estimators="$preset" --out="$OUT/$name" --plots=false)
  [ -n "$cfg" ] && args+=(--config="$cfg")
  /usr/bin/time -v "$bin" "${args[@]}" >/dev/null 2>"$OUT/$name.time"
}
for r in $(seq 1 "$REPEATS"); do
  [ "${VIKD_BENCH_TABLE_ONLY:-0}" = 1 ] && break
  run "fg_ik_20hz.$r" FG-IK
  run "fg_ik_20hz_full.$r" FG-IK "$OUT/full.yaml"
  run "fg_ik_40hz.$r" FG-IK data/config/fg_ik_40hz.yaml
  run "fg_ik_40hz_full.$r" FG-IK "$OUT/fg_ik_40hz_full.yaml"
  run "fg_ikd_20hz.$r" FG-IKD
  run "fg_ikd_20hz_full.$r" FG-IKD "$OUT/full.yaml"
  run "fg_ikd_40hz.$r" FG-IKD data/config/fg_ikd_40hz.yaml
  run "fg_ikd_40hz_nobatch.$r" FG-IKD "$OUT/fg_ikd_40hz_nobatch.yaml"
  run "fg_ikd_40hz_full.$r" FG-IKD "$OUT/fg_ikd_40hz_full.yaml"
  run "fg_ik_20hz_ceres.$r" FG-IK "$OUT/ceres_backend.yaml"
  run "fg_ikd_20hz_ceres.$r" FG-IKD "$OUT/ceres_backend.yaml"
  if [ -n "$BASELINE" ]; then
    run "fg_ik_20hz_base.$r" FG-IK "" "$BASELINE"
    run "fg_ikd_20hz_base.$r" FG-IKD "" "$BASELINE"
    run "fg_ikd_40hz_base.$r" FG-IKD "$OUT/fg_ikd_40hz_base.yaml" "$BASELINE"
  fi
done
/usr/bin/python3 - "$OUT" "$REPEATS" "$BASELINE" <<'PY'
import glob, json, re, statistics, sys
out, repeats, baseline = sys.argv[1], int(sys.argv[2]), sys.argv[3]
names = ["fg_ik_20hz", "fg_ik_20hz_full", "fg_ik_40hz", "fg_ik_40hz_full", "fg_ikd_20hz",
         "fg_ikd_20hz_full", "fg_ikd_40hz", "fg_ikd_40hz_nobatch", "fg_ikd_40hz_full",
         "fg_ik_20hz_ceres", "fg_ikd_20hz_ceres"]
if baseline:
    names += ["fg_ik_20hz_base", "fg_ikd_20hz_base", "fg_ikd_40hz_base"]
print(f"median of {repeats} interleaved runs (by real-time factor); RTF range in brackets")
print("| run | nodes | update ms p50 / p90 / p99 / max | solve ms p50 | marg. ms p50 | RTF | peak RSS [MB] | APE [m] |")
print("|---|---|---|---|---|---|---|---|")
medians = {}
for name in names:
    runs = []
    for r in range(1, repeats + 1):
        m = json.load(open(glob.glob(f"{out}/{name}.{r}/*/*/metrics.json")[0]))
        rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)",
                            open(f"{out}/{name}.{r}.time").read()).group(1))
        runs.append((m["realtime_factor"], m, rss))
    runs.sort(key=lambda x: x[0])
    rtf, m, rss = runs[len(runs) // 2]
    u, t = m["update_ms"], m["timing"]
    print(f"| {name} | {m['nodes']} | {u['median']:.2f} / {u['p90']:.2f} / {u['p99']:.2f} / {u['max']:.2f} | "
          f"{t['solve_ms_median']:.2f} | {t['marginalize_ms_median']:.2f} | {rtf:.1f} "
          f"[{runs[0][0]:.1f}–{runs[-1][0]:.1f}] | {rss / 1024:.0f} | {m['ape']['rmse']:.3f} |")
    medians[name] = [json.load(open(glob.glob(f"{out}/{name}.{r}/*/*/metrics.json")[0]))
                     ["update_ms"]["median"] for r in range(1, repeats + 1)]
# Same-run ratios of the median update time: full re-solve / incremental, per repetition.
print()
pairs = [("fg_ik_20hz", "fg_ik_20hz_full"), ("fg_ik_40hz", "fg_ik_40hz_full"),
         ("fg_ikd_20hz", "fg_ikd_20hz_full"), ("fg_ikd_40hz_nobatch", "fg_ikd_40hz_full"),
         ("fg_ikd_40hz", "fg_ikd_40hz_full")]
if baseline:
    print(f"*_base: {baseline}")
    pairs += [("fg_ik_20hz", "fg_ik_20hz_base"), ("fg_ikd_20hz", "fg_ikd_20hz_base"),
              ("fg_ikd_40hz", "fg_ikd_40hz_base")]
for fast, slow in pairs:
    ratios = [b / a for a, b in zip(medians[fast], medians[slow])]
    print(f"median update {slow} / {fast}: {statistics.median(ratios):.2f} "
          f"(per repetition {', '.join(f'{x:.2f}' for x in ratios)})")
PY
