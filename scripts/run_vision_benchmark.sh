#!/usr/bin/env bash
# Vision benchmark of docs/RESULTS.md: FG-VIK and FG-VIKD on a rendered 60 s flat sequence
# (seed 42, camera 0 at 20 Hz through the image front-end), front-end included, with the
# runner's own timing. Each preset runs with keyframe nodes (vision_nodes: keyframes) and with a
# node at every frame, and each with the front-end on its own thread (the default) and inline
# (frontend_thread: false) for the per-stage split. Every run is repeated VIKD_BENCH_REPEATS
# times (default 3), interleaved; the table shows the run with the median real-time factor.
# VIKD_BENCH_CONFIGS picks a subset of the configurations (e.g. "keyframes keyframes_inline").
# The rendered sequence is cached (scripts/sim_cache.sh); rendering takes a few minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/sim_cache.sh
BUILD_DIR=${VIKD_BUILD_DIR:-build}
OUT=${VIKD_BENCH_OUT:-out/bench_vision}
REPEATS=${VIKD_BENCH_REPEATS:-3}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)" --target vikd_run vikd_simulate >/dev/null
SEQ="$OUT/flat_60s_seed42_rendered"
simulate_cached "$SEQ" "$BUILD_DIR"/apps/vikd_simulate --scenario=flat --duration_s=60 --seed=42 \
  --render_images
mkdir -p "$OUT"
printf 'vision_nodes: keyframes\n' >"$OUT/keyframes.yaml"
printf 'vision_nodes: keyframes\nfrontend_thread: false\n' >"$OUT/keyframes_inline.yaml"
printf 'frontend_thread: false\n' >"$OUT/frames_inline.yaml"
printf '{}\n' >"$OUT/frames.yaml"
run() {  # name preset config
  local args=(--sequence="$SEQ" --estimators="$2" --out="$OUT/$1" --plots=false --config="$3")
  "$BUILD_DIR"/apps/vikd_run "${args[@]}" >/dev/null 2>"$OUT/$1.log"
}
CONFIGS=${VIKD_BENCH_CONFIGS:-keyframes keyframes_inline frames frames_inline}
for r in $(seq 1 "$REPEATS"); do
  [ "${VIKD_BENCH_TABLE_ONLY:-0}" = 1 ] && break
  for c in $CONFIGS; do
    run "fg_vikd_$c.$r" FG-VIKD "$OUT/$c.yaml"
    run "fg_vik_$c.$r" FG-VIK "$OUT/$c.yaml"
  done
done
/usr/bin/python3 - "$OUT" "$REPEATS" "$CONFIGS" <<'PY'
import glob, json, sys
out, repeats, configs = sys.argv[1], int(sys.argv[2]), sys.argv[3].split()
print(f"median of {repeats} interleaved runs (by real-time factor); RTF range in brackets")
print("| run | node frames | features per frame | front-end ms per frame | update ms p50 / p99 "
      "| solve ms p50 | marg. ms p50 | RTF | APE [m] |")
print("|---|---|---|---|---|---|---|---|---|")
for preset in ("fg_vikd", "fg_vik"):
    for c in configs:
        runs = []
        for r in range(1, repeats + 1):
            m = json.load(open(glob.glob(f"{out}/{preset}_{c}.{r}/*/*/metrics.json")[0]))
            runs.append((m["realtime_factor"], m))
        runs.sort(key=lambda x: x[0])
        rtf, m = runs[len(runs) // 2]
        u, t = m["update_ms"], m["timing"]
        print(f"| {preset}_{c} | {m['vision_node_frames']:.0f} | {m['frontend_features_per_frame']:.0f} | "
              f"{m['frontend_mean_ms']:.1f} | {u['median']:.2f} / {u['p99']:.2f} | "
              f"{t['solve_ms_median']:.2f} | {t['marginalize_ms_median']:.2f} | {rtf:.1f} "
              f"[{runs[0][0]:.1f}–{runs[-1][0]:.1f}] | {m['ape']['rmse']:.4f} |")
PY
